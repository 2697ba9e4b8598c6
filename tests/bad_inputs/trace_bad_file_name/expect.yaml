about: a trace file not named run_<n>.csv
fails_at: data
failing:
- tr
fragments:
- run1.csv
- not a trace file name
- run_<n>.csv
