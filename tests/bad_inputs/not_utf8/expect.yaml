about: an avalanches.csv saved as Latin-1 with an accented note
fails_at: data
failing:
- latin
fragments:
- avalanches.csv
- not UTF-8
- save it with UTF-8 encoding
