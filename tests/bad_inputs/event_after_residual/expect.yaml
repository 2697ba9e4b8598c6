about: an avalanche row after the residual
fails_at: data
failing:
- after
fragments:
- avalanches.csv, line 6, column 'event'
- '''avalanche'' row after the residual of run 1 (line 5)'
- move it to the end
