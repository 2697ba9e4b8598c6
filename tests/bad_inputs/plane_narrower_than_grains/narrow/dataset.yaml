description: "Malformed on purpose, for the bad-input tests: narrow"
material: glass beads
grain_diameter_mm: 0.75
grain_density_kg_m3: 2500
packing_fraction: 0.6
plane_length_mm: 300
plane_width_mm: 12
