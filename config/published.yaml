# Every number of Benito et al., EPL 100, 34004 (2012) that the pipeline reproduces, with its
# source and the tolerance within which a reproduction counts as agreeing.
#
# Each entry: quantity (unique id), source (where in the paper), value, tolerance (absolute, in
# the quantity's unit), and `from`, which says where the reproduced number is read:
#   kind: fit         -> results/tables/fits.csv, the row of that grain size, plane and curve
#   kind: collapse    -> results/collapse.json, key
#   kind: per_spacing -> results/collapse.json per_spacing entry of that spacing, key
#   kind: mean_difference -> mean over bottom grain sizes of start minus stop of a parameter
# (the reported fits and collapse, the likelihood's); the validation table gives each number by
# the paper's own procedure beside it (results/tables/fits_two_stage.csv and
# results/collapse_two_stage.json, read the same way).
#
# Tolerances: angles measured far below theta2 (the small grains' theta2 lies beyond the 45
# degree tilt limit) carry wider ones, since the fit extrapolates there.
cite: "J. Benito, Y. Bertho, I. Ippolito, P. Gondret, EPL 100, 34004 (2012)"
quantities:
  # Fig. 2 caption: fits of eq. (1) without nails
  - {quantity: theta1_start_dg0.33, source: "Fig. 2", value: 27.6, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.33, plane: bottom, curve: start, column: theta1_deg}}
  - {quantity: theta2_start_dg0.33, source: "Fig. 2", value: 59.1, tolerance: 4.0, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.33, plane: bottom, curve: start, column: theta2_deg}}
  - {quantity: lambda_start_dg0.33, source: "Fig. 2", value: 0.31, tolerance: 0.08, unit: mm,
     from: {kind: fit, grain_diameter_mm: 0.33, plane: bottom, curve: start, column: lambda_mm}}
  - {quantity: theta1_start_dg0.75, source: "Fig. 2, Fig. 4", value: 25.4, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, plane: bottom, curve: start, column: theta1_deg}}
  - {quantity: theta2_start_dg0.75, source: "Fig. 2, Fig. 4", value: 46.9, tolerance: 2.0, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, plane: bottom, curve: start, column: theta2_deg}}
  - {quantity: lambda_start_dg0.75, source: "Fig. 2", value: 0.71, tolerance: 0.15, unit: mm,
     from: {kind: fit, grain_diameter_mm: 0.75, plane: bottom, curve: start, column: lambda_mm}}
  - {quantity: theta1_start_dg1.2, source: "Fig. 2", value: 19.1, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 1.2, plane: bottom, curve: start, column: theta1_deg}}
  - {quantity: theta2_start_dg1.2, source: "Fig. 2", value: 36.4, tolerance: 1.0, unit: deg,
     from: {kind: fit, grain_diameter_mm: 1.2, plane: bottom, curve: start, column: theta2_deg}}
  - {quantity: lambda_start_dg1.2, source: "Fig. 2", value: 1.1, tolerance: 0.2, unit: mm,
     from: {kind: fit, grain_diameter_mm: 1.2, plane: bottom, curve: start, column: lambda_mm}}
  - {quantity: theta1_stop_dg0.33, source: "Fig. 2", value: 23.1, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.33, plane: bottom, curve: stop, column: theta1_deg}}
  - {quantity: theta2_stop_dg0.33, source: "Fig. 2", value: 58.8, tolerance: 4.0, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.33, plane: bottom, curve: stop, column: theta2_deg}}
  - {quantity: lambda_stop_dg0.33, source: "Fig. 2", value: 0.31, tolerance: 0.08, unit: mm,
     from: {kind: fit, grain_diameter_mm: 0.33, plane: bottom, curve: stop, column: lambda_mm}}
  - {quantity: theta1_stop_dg0.75, source: "Fig. 2, Fig. 4", value: 22.7, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, plane: bottom, curve: stop, column: theta1_deg}}
  - {quantity: theta2_stop_dg0.75, source: "Fig. 2, Fig. 4", value: 46.3, tolerance: 2.0, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, plane: bottom, curve: stop, column: theta2_deg}}
  - {quantity: lambda_stop_dg0.75, source: "Fig. 2", value: 0.79, tolerance: 0.15, unit: mm,
     from: {kind: fit, grain_diameter_mm: 0.75, plane: bottom, curve: stop, column: lambda_mm}}
  - {quantity: theta1_stop_dg1.2, source: "Fig. 2", value: 17.3, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 1.2, plane: bottom, curve: stop, column: theta1_deg}}
  - {quantity: theta2_stop_dg1.2, source: "Fig. 2", value: 35.5, tolerance: 1.0, unit: deg,
     from: {kind: fit, grain_diameter_mm: 1.2, plane: bottom, curve: stop, column: theta2_deg}}
  - {quantity: lambda_stop_dg1.2, source: "Fig. 2", value: 1.1, tolerance: 0.2, unit: mm,
     from: {kind: fit, grain_diameter_mm: 1.2, plane: bottom, curve: stop, column: lambda_mm}}
  # Fig. 4 caption: fakir fits at d_g = 0.75 mm (theta2 and lambda held at the bottom fit)
  - {quantity: theta1_start_dg0.75_spacing14, source: "Fig. 4", value: 26.7, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, nail_spacing_mm: 14.142, curve: start, column: theta1_deg}}
  - {quantity: theta1_start_dg0.75_spacing7, source: "Fig. 4", value: 31.1, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, nail_spacing_mm: 7.071, curve: start, column: theta1_deg}}
  - {quantity: theta1_stop_dg0.75_spacing14, source: "Fig. 4", value: 24.8, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, nail_spacing_mm: 14.142, curve: stop, column: theta1_deg}}
  - {quantity: theta1_stop_dg0.75_spacing7, source: "Fig. 4", value: 29.8, tolerance: 0.7, unit: deg,
     from: {kind: fit, grain_diameter_mm: 0.75, nail_spacing_mm: 7.071, curve: stop, column: theta1_deg}}
  # Fig. 5 caption: slopes of delta tan(theta1) against d_g
  - {quantity: slope_vs_dg_spacing14, source: "Fig. 5", value: 0.07, tolerance: 0.015, unit: 1/mm,
     from: {kind: per_spacing, nail_spacing_mm: 14.142, key: slope_per_mm}}
  - {quantity: slope_vs_dg_spacing7, source: "Fig. 5", value: 0.22, tolerance: 0.03, unit: 1/mm,
     from: {kind: per_spacing, nail_spacing_mm: 7.071, key: slope_per_mm}}
  # Fig. 6 caption: the collapse
  - {quantity: collapse_slope, source: "Fig. 6", value: 5.5, tolerance: 0.6, unit: "1",
     from: {kind: collapse, key: slope}}
  # Text: alpha h_s = 5.5 d_g with alpha = 5 +- 1 gives h_s ~ d_g
  - {quantity: h_s_over_d, source: "Section Modelling", value: 1.1, tolerance: 0.2, unit: "1",
     from: {kind: collapse, key: h_s_over_d}}
  # Text: start above stop by about 2 degrees for theta1
  - {quantity: theta1_start_minus_stop, source: "Section Results", value: 2.0, tolerance: 1.2, unit: deg,
     from: {kind: mean_difference, column: theta1_deg}}
