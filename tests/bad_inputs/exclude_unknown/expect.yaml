about: config exclude names a dataset that does not exist
fails_at: parse
failing: []
fragments:
- '''exclude'' names dataset ''dg0.57_bottom'''
- remove it from 'exclude'
config:
  exclude:
  - dg0.57_bottom
