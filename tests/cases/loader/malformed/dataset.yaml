description: "Malformed on purpose: every line below the header breaks one rule"
material: glass beads
grain_diameter_mm: 750
grain_density_kg_m3: 2500
packing_fraction: 0.6
plane_length_mm: 300
plane_width_mm: 180
nail_diameter_mm: 2.0
nail_spacing_mm: 1.5
synthetic: true
grain_diamter_sd_mm: 0.07
