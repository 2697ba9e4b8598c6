about: a dataset folder without avalanches.csv
fails_at: parse
failing: []
fragments:
- avalanches.csv
- 'missing: every dataset folder needs dataset.yaml and avalanches.csv'
- add the avalanche log
