about: a trace of a run that runs.csv does not list
fails_at: data
failing:
- tr
fragments:
- run_2.csv
- run 2 is not in runs.csv
