about: the last line was cut off while saving
fails_at: data
failing:
- cut
fragments:
- avalanches.csv, line 4
- cut off
- complete the last line
