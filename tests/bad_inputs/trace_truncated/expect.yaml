about: a trace file cut off halfway through the run
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- recording stopped
- whole run's trace
