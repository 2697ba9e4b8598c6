about: a dataset folder name with a non-ASCII letter
fails_at: parse
failing: []
fragments:
- dg0.75_µ
- dataset id 'dg0.75_µ' has characters other than
- rename the folder
