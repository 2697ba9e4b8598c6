"""Speed against accuracy of the uncertainty methods, measured on virtual-bench replicates.

One replicate is a small experiment with a known truth: three grain sizes, each on the plane
without nails and on the paper's two fakir planes (D = 2 mm, Delta = 10 sqrt(2) and 5 sqrt(2)
mm), 16 runs per dataset as in the bundled data (config/bench/paper.yaml).  That is a third of
the bundled data's grain sizes, to keep the cost down.  Its truth is drawn around the paper's
calibration, so the coverage is not that of one lucky truth:

- the grain sizes are log-uniform, one in each third (log scale) of 0.3-1.2 mm, the range
  where the Fig. 2 caption gives fit values (below it theta2 lies so far above the 45 degree
  maximum tilt that it is an extrapolation);
- theta1, theta2 and lambda/d_g follow the calibration's trend in d_g (interpolated in log d_g),
  then are perturbed: theta1_start by U(-2, 2) deg, tan(theta2_start) by a factor U(0.92, 1.08),
  lambda/d_g by U(0.75, 1.33); the stop curve keeps the calibration's start-stop gaps scaled by
  U(0.75, 1.25), and its lambda the calibration's stop/start ratio times U(0.9, 1.1);
- the collapse slope is U(3.5, 7.5) (the paper: 5.5), so Delta tan(theta1) = slope D d_g/Delta^2
  exactly; a grain whose fakir theta1 would come within 4 deg of theta2 is drawn again.

Each replicate is simulated with ``fakirplane.bench``, passed through the raw-file text format and
``science.thickness.weighings.thickness_points`` (so the analysis sees exactly what it would read
from disk), and analysed as the pipeline does: ``fits.fit_points`` on the bottom datasets, then on
the fakir datasets with the bottom fit as reference, then ``weighted_line.collapse_points`` and
``weighted_line.collapse_summary``; and by ``study.joint_least_squares.joint_fit``.  The estimates
are scored against the truth: bias, RMSE, coverage of the 95% intervals, mean interval width, and
the seconds each dataset costs.  The fitted theta1, theta2 and lambda do not depend on the
uncertainty method (it only sets the interval), so their bias and RMSE agree between methods run on
the same replicates; the collapse slope does, a little, because its fit weights each point by the
propagated uncertainty of Delta tan(theta1).

Cramer-Rao bound of the collapse slope (``slope_crlb``): the Fisher information of all the
replicate's points under the bench's noise model, computed numerically, with these
approximations:

- the design (the true thickness before and after every avalanche, from the truth) is taken as
  fixed, and the angle residual of a point is Gaussian, independent between points, of variance
  trigger_sd_deg^2 (start) or stop_sd_deg^2 (stop) plus angle_resolution_deg^2 / 12 (reading);
  the tilt's monotonicity (an avalanche never below the previous angle) and the redraw of a stop
  that would not release the layer, both truncations, are ignored;
- the run-to-run packing-fraction scatter makes every thickness of a run wrong by the same
  factor (sd packing_fraction_sd / packing_fraction); linearised, it adds to a run's angle
  residuals a common term g_i delta with g_i = h_i d(theta)/dh, so a run's covariance is
  diag(sigma_i^2) + (sd_phi/phi)^2 g g^T (inverted by Sherman-Morrison); the dependence of that
  covariance on the parameters is neglected;
- spill losses, the balance resolution and the grain-size dispersion are neglected, and points
  whose true thickness is 0 (a layer drained completely, a censored observation) are left out.

The model parameters are theta1_inf, theta2 and log lambda per (grain size, curve), and the
collapse slope; the bound is the slope's element of the inverse Fisher matrix.  Efficiency is
the mean bound over the replicates divided by the observed variance of the slope's error.

The experiment planner is built on the same parts: ``design`` (a design and its priors),
``information`` (the expected Fisher information of a design, the fast answer, with the
point and run terms of ``crlb``), ``design_check`` (its replicates through the reported
estimator, the checked answer) and ``planning`` (the answers: runs for a target, the additions
ranked, the limits).

Pure functions: no file I/O (the workflow scripts read the calibration and write the tables).
"""
