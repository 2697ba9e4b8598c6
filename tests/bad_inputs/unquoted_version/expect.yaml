about: synthetic data with an unquoted generator_version
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 10, key 'generator_version'
- '''generator_version'' must be a string, not 1.1'
- 'generator_version: "1.1"'
