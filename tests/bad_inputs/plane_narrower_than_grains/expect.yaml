about: a plane only 16 grains wide (a width in the wrong unit)
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 7, key 'plane_width_mm'
- holds only 16 grains
- are in millimetres
