about: an avalanche angle below the previous one
fails_at: data
failing:
- decr
fragments:
- avalanches.csv, line 4, column 'angle_deg'
- avalanche angle 23.1 is below the previous avalanche's 24.6 (line 3)
- check the row order
