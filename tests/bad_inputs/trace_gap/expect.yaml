about: a 20 s gap in a trace
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- gaps in the recording
- longest 20.5 s
- line 32
