about: a trace with a mass_kg column
fails_at: data
failing:
- tr
fragments:
- run_1.csv, line 1
- missing column mass_g
- grams, not kilograms
