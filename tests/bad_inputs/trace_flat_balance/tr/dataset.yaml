description: "Malformed on purpose, for the bad-input tests: a balance whose reading never changes"
material: glass beads
grain_diameter_mm: 0.75
grain_density_kg_m3: 2500
packing_fraction: 0.6
plane_length_mm: 300
plane_width_mm: 180
balance_resolution_g: 0.01
angle_resolution_deg: 0.01
max_tilt_deg: 45
