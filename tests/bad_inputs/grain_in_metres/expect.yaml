about: grain diameter given in metres
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 3, key 'grain_diameter_mm'
- 0.00075 is outside the physical range
- '>= 0.01'
