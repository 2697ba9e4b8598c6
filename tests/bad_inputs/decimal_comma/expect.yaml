about: masses and angles with a decimal comma, as a European spreadsheet writes
fails_at: data
failing:
- comma
fragments:
- avalanches.csv, line 3, column 'angle_deg'
- decimal comma
- 'use a decimal point: 24.6'
- avalanches.csv, line 4, column 'mass_g'
- '22.8'
