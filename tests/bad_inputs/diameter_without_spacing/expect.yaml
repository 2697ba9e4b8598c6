about: nails with a diameter and no spacing
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 8, key 'nail_diameter_mm'
- '''nail_diameter_mm'' is given but ''nail_spacing_mm'' is not'
- add 'nail_spacing_mm'
