about: every mass written in milligrams
fails_at: data
failing:
- mg
fragments:
- avalanches.csv, line 2, column 'mass_g'
- thicker than 100 d_g
- mass_g is in milligrams (divide the masses by 1000)
