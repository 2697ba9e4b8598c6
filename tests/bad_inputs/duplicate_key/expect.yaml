about: a key given twice
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 8, key 'packing_fraction'
- appears twice (first on line 5)
- keep one of the two lines
