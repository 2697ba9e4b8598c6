about: plane length given in metres
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 6, key 'plane_length_mm'
- looks like metres
- 'plane_length_mm: 300'
