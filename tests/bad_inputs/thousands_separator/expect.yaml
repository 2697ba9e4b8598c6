about: a mass written 1,234.5 (quoted) and 1,234.5 (unquoted)
fails_at: data
failing:
- thou
fragments:
- avalanches.csv, line 2, column 'mass_g'
- thousands separator
- '1234.5'
- avalanches.csv, line 4
- splits it
