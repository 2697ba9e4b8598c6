about: traces/ without runs.csv
fails_at: parse
fragments:
- tr/runs.csv
- 'missing: a dataset given as traces needs runs.csv and traces/'
