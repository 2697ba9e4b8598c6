# Hand-written example for the loader tests: glass beads on the denser fakir plane.
description: "Hand-written example, 0.75 mm glass beads, nails D = 2 mm, spacing 5*sqrt(2) mm"
material: glass beads
grain_diameter_mm: 0.75
grain_diameter_sd_mm: 0.075
grain_density_kg_m3: 2500
packing_fraction: 0.6
packing_fraction_sd: 0.02
plane_length_mm: 300
plane_width_mm: 180
nail_diameter_mm: 2.0
nail_spacing_mm: 7.07
nail_lattice: square
balance_resolution_g: 0.1
angle_resolution_deg: 0.1
synthetic: true
generator: hand-written
generator_version: "1"
seed: 0
