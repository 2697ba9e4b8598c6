about: a balance log that stops before the run, beside a tilt log that goes on
fails_at: data
failing:
- tr
fragments:
- run_1_balance.csv
- the trace ends at 26 deg, but runs.csv says the tilt reached 30 deg
- give the whole run
