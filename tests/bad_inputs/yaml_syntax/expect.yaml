about: 'a value with an unquoted '': '' (invalid YAML)'
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 2
- not valid YAML
- quote text
