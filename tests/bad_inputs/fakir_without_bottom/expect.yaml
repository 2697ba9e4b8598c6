about: a fakir plane whose grain size has no plane-without-nails dataset
fails_at: parse
failing: []
fragments:
- dataset.yaml
- grain_diameter_mm=0.75 has no reference
- add a dataset of the same grains on the plane without nails
