about: a ';'-separated export
fails_at: data
failing:
- semi
fragments:
- avalanches.csv, line 1
- separated by ';'
- comma-separated
