about: NaN in a mass and an empty angle
fails_at: data
failing:
- nan
fragments:
- avalanches.csv, line 3, column 'mass_g'
- '''NaN'', not a finite number'
- avalanches.csv, line 4, column 'angle_deg'
- is empty
