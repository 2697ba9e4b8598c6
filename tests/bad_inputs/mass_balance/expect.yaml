about: outflow plus residual is 10% short of the pour
fails_at: data
failing:
- balance
fragments:
- avalanches.csv, column 'mass_g'
- mass balance does not close
- 'run 1:'
- lost
- above the error limit 0.05
- check the weighings of this run
