about: a packing fraction of 0.9 (above random close packing)
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 5, key 'packing_fraction'
- '''packing_fraction'' = 0.9 is outside the physical range'
- <= 0.74
- check the value and its unit
