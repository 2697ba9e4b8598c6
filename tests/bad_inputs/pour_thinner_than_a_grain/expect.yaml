about: one run pours less than a grain layer (20 g on a 300 x 180 mm plane)
fails_at: data
failing:
- thin
fragments:
- avalanches.csv, line 6, column 'mass_g'
- the pour of run 2 (1 of 3)
- h/d_g = 0.329, thinner than 0.5 d_g
- check the poured mass_g
