about: plane length and width given in centimetres
fails_at: data
failing:
- cm_plane
fragments:
- avalanches.csv, line 2, column 'mass_g'
- h/d_g = 247
- thicker than 100 d_g
- plane_length_mm and plane_width_mm are in centimetres
