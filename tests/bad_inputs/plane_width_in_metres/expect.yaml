about: plane width given in metres
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 7, key 'plane_width_mm'
- looks like metres
- 'plane_width_mm: 180'
