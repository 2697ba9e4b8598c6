about: a run given both as one trace and as the two logs
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- run 1 is given both as one trace and as separate logs (run_1_balance.csv, run_1_tilt.csv)
- keep one form
