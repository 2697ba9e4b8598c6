about: a balance whose reading never changes
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- never changes
- not recording
