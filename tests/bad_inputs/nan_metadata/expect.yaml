about: a packing fraction written .nan
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 5, key 'packing_fraction'
- '''packing_fraction'' is nan, not a finite number'
