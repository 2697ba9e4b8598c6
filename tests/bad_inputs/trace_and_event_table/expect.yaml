about: a folder with both avalanches.csv and traces
fails_at: parse
fragments:
- holds both avalanches.csv and traces
- keep one
