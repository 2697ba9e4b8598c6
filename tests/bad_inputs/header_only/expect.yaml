about: a header and no rows
fails_at: data
failing:
- hdr
fragments:
- avalanches.csv, line 1
- header but no data rows
- add one row per weighing
