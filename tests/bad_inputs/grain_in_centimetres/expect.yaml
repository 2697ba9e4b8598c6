about: grain diameter written in centimetres (0.075 for 0.75 mm beads)
fails_at: data
failing:
- cm_grain
fragments:
- avalanches.csv, line 2, column 'mass_g'
- h/d_g = 133
- grain_diameter_mm is in centimetres (multiply it by 10)
