about: the masses of one run written in kilograms
fails_at: data
failing:
- kg_run
fragments:
- avalanches.csv, line 6, column 'mass_g'
- the pour of run 2 (1 of 3)
- h/d_g = 0.00247
- in kilograms
