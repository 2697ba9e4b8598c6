about: one run with two pours
fails_at: data
failing:
- twopour
fragments:
- avalanches.csv, line 5, column 'event'
- run 1 has a second pour (first on line 2)
- own run number
