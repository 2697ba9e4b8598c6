description: "Malformed on purpose, for the bad-input tests: bomb"
material: glass beads
grain_diameter_mm: 0.75
grain_density_kg_m3: 2500
packing_fraction: 0.6
plane_length_mm: 300
plane_width_mm: 180
notes: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
n0: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
n1: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
n2: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
n3: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
n4: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
n5: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
n6: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
n7: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
