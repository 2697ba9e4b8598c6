about: every mass written in kilograms
fails_at: data
failing:
- kg
fragments:
- avalanches.csv, line 2, column 'mass_g'
- runs 1, 2, 3 (3 of 3)
- thinner than 0.5 d_g
- mass_g is in kilograms (multiply the masses by 1000)
