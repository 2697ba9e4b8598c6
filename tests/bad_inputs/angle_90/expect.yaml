about: an angle of 90 degrees and one of 95
fails_at: data
failing:
- ninety
fragments:
- avalanches.csv, line 3, column 'angle_deg'
- 90 is outside [0, 90) degrees
- avalanches.csv, line 4, column 'angle_deg'
- 95 is outside
- from the horizontal in degrees
