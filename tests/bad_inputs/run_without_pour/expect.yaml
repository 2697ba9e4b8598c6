about: the second run has no pour row
fails_at: data
failing:
- nopour
fragments:
- avalanches.csv, line 6, column 'event'
- run 2 has no pour row
- 2,pour,0,
