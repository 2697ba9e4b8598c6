about: a reading of 1e6 g, beyond any balance's range
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- beyond
- 1e+06 g
- line 32
- delete those rows
