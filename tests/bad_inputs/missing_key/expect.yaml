about: packing_fraction left out
fails_at: parse
failing: []
fragments:
- dataset.yaml
- key 'packing_fraction'
- required key 'packing_fraction' is missing
- 'add a line ''packing_fraction: ...'''
