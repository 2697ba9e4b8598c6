about: traces/ without runs.csv
fails_at: data
failing:
- tr
fragments:
- runs.csv
- 'missing: a dataset given as traces needs runs.csv'
