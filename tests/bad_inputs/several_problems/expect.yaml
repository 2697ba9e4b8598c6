about: 'four different mistakes in one file: every one is reported at once'
fails_at: data
failing:
- many
fragments:
- 4 problems
- avalanches.csv, line 3
- avalanches.csv, line 4
- avalanches.csv, line 5
- avalanches.csv, line 6
- mass_g -31.2 is negative
- unknown event 'avalanch'
- 90 is outside
- '''abc'' is not a number'
