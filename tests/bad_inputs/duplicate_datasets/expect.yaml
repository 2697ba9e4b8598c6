about: two datasets with the same grains and plane, not pooled
fails_at: parse
failing: []
fragments:
- first/dataset.yaml
- second/dataset.yaml
- 2 datasets share grain_diameter_mm=0.75
- 'pool_duplicates: true'
