"""The reported estimator: the likelihood of a series (every plane of one grain size). Entry points:

- ``series.fit_series_ml``: the fit of one series, with its tables;
- ``series.fit_likelihood``, ``series.plane_data``, ``series.collapse_inputs``: its pieces (study);
- ``censoring.run_ends``, ``censoring.with_run_ends``: how each run ended, censored or drained;
- ``influence.points_influence``: each point's influence on its curve's theta1;
- ``bounds.bound_flags``: the (plane, curve) rows whose estimate or noise level sits at a bound;
- ``contamination``: the mixture per point (an early trigger, a layer let out early), its share
  per curve and each point's outlier probability.
"""
