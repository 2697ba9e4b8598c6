about: a trace whose time goes back
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- time does not increase
- lines 12, 13
- "column 'time_s'"
