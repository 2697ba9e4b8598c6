about: a balance log without the tilt log beside it
fails_at: data
failing:
- tr
fragments:
- run_1_balance.csv
- the balance log of run 1 has no tilt log beside it
- traces/run_1_tilt.csv
- add the run
