about: config include names a path outside raw_data ('../x')
fails_at: parse
failing: []
fragments:
- '''include'' names dataset ''../x'', which is not in'
- remove it from 'include'
config:
  include:
  - ../x
