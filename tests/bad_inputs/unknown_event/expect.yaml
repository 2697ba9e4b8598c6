about: a misspelt event name
fails_at: data
failing:
- event
fragments:
- avalanches.csv, line 4, column 'event'
- unknown event 'avalance'
- did you mean 'avalanche'?
