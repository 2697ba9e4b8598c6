about: a negative avalanche mass
fails_at: data
failing:
- neg
fragments:
- avalanches.csv, line 3, column 'mass_g'
- -31.2 is negative
- '>= 0'
