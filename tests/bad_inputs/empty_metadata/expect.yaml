about: an empty dataset.yaml
fails_at: parse
failing: []
fragments:
- dataset.yaml
- file is empty
- write the required keys
