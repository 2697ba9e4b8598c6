about: a dataset folder name with a space
fails_at: parse
failing: []
fragments:
- dg 0.75
- dataset id 'dg 0.75' has characters other than
- rename the folder
