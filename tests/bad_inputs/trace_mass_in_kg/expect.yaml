about: balance readings in kilograms
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- look like kilograms
- in grams
