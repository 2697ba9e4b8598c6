about: a !!python/object tag (must never be constructed)
fails_at: parse
failing: []
fragments:
- dataset.yaml
- not valid YAML
- remove tags
