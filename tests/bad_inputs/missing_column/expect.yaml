about: the angle column is named 'angle' and the mass column 'Mass_g'
fails_at: data
failing:
- col
fragments:
- avalanches.csv, line 1, column 'angle_deg'
- required column 'angle_deg' is missing
- rename column 'angle' to 'angle_deg'
- rename column 'Mass_g' to 'mass_g'
