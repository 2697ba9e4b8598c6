about: nail spacing 1.5 mm with 2 mm nails
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 9, key 'nail_spacing_mm'
- nail_spacing_mm = 1.5 is not larger than nail_diameter_mm = 2.0
- centre-to-centre distance
