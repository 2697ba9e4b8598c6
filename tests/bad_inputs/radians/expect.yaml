about: angles written in radians
fails_at: data
failing:
- rad
fragments:
- avalanches.csv, line 3, column 'angle_deg'
- look like radians
- 180/pi
