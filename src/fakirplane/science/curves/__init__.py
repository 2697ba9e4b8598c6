"""The paper's least-squares fits of the law to one curve at a time. Entry points:

- ``fits.fit_points_or_reason``: the fit of one curve's points, or why it cannot be made;
- ``fits.fit_bottom``, ``fits.fit_fakir``: the fit of a plane without nails, of a fakir plane;
- ``fits.start_values``, ``fits.fakir_start``: the starting values the likelihood starts from;
- ``least_squares.least_squares``: the bounded least-squares problem of one curve (the study);
- ``model_comparison.compare_laws``: which law fits a curve better, by AIC.
"""
