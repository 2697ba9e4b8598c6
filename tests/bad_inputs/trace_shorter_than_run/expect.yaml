about: a trace that stops before its run
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- the trace ends at 22 deg
- reached 30 deg
- recording stopped
