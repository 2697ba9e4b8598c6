about: a misspelt key
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 3, key 'grain_diamter_mm'
- unknown key 'grain_diamter_mm'
- did you mean 'grain_diameter_mm'?
- required key 'grain_diameter_mm' is missing
