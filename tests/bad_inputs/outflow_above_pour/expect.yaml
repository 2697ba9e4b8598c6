about: the collected masses add up to more than was poured
fails_at: data
failing:
- over
fragments:
- avalanches.csv, line 4, column 'mass_g'
- cumulative outflow 160 g exceeds the poured 150 g
- a missing pour row merges two runs
