about: runs.csv lists a run without a trace
fails_at: data
failing:
- tr
fragments:
- runs.csv
- run 2 has no trace (traces/run_2.csv, or run_2_balance.csv and run_2_tilt.csv)
- add its trace
