about: a pour at a non-zero angle
fails_at: data
failing:
- tilted
fragments:
- avalanches.csv, line 2, column 'angle_deg'
- pour at angle_deg 5
- set angle_deg to 0
