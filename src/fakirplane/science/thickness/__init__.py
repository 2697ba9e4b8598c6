"""The layer's thickness from the weighings of each run. Entry points:

- ``weighings.thickness_points``: the points table (angle, thickness, its sd) of every avalanche;
- ``weighings.mass_balance``: the closure of each run's mass budget, graded;
- ``weighings.packing_rel_sd``: the packing fraction's relative sd, shared with the likelihood
  (the thickness one gram makes, ``domain.mm_per_g``, is a rule of the domain).
"""
