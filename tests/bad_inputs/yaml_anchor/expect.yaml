about: a harmless-looking anchor and alias (width = length)
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 6
- YAML anchor '&side' is not allowed
- dataset.yaml, line 7
- alias '*side'
