"""The layer's thickness from the weighings of each run. Entry points:

- ``weighings.thickness_points``: the points table (angle, thickness, its sd) of every avalanche;
- ``weighings.mass_balance``: the closure of each run's mass budget, graded;
- ``weighings.packing_rel_sd``, ``weighings.mm_per_g``: the packing fraction's relative sd, and
  the thickness one gram makes, shared with the likelihood.
"""
