# The small end-to-end configuration (Snakemake's .test convention): the three datasets of one
# grain size, no validation against the paper, no manuscript. From the repository's root:
#   .venv/bin/snakemake --directory .test --cores 2
# builds into .test/results/ in about 13 s. The tests run it wherever every dataset is not needed.
# Paths are relative to .test/, the working directory of such a run.

# Folder holding one sub-folder per dataset (dataset.yaml + avalanches.csv). Never written to.
raw_data: ../raw_data

# Optional dataset selection by id (folder name). Empty include = every dataset found.
include: [dg0.75_bottom, dg0.75_D2_S7.07, dg0.75_D2_S14.14]
exclude: []

# Two datasets with the same grain size and plane are refused unless pooled into one fit.
pool_duplicates: false

# Stability law fitted: "hyperbolic" (eq. 1 of the paper) or "exponential".
law: hyperbolic

mass_balance:
  warn_fraction: 0.01   # closure |outflow + residual - pour| / pour above this: warning in qc.csv
  error_fraction: 0.05  # above this: the dataset is rejected

# Datasets given as balance traces (runs.csv + traces/, raw_data/README.md): how their
# avalanches are found. The defaults suit a 10 Hz balance of 0.05 g noise; see
# docs/detection.md for which setting to change when.
detection:
  method: episodes         # episodes (one flow episode, one avalanche) | rates (the earlier detector)
  flagged: keep            # keep | merge | drop the events flagged small or near_noise (measured best: keep)
  estimate_lag: false      # estimate the balance lag from the traces when dataset.yaml declares none (measured: does not pay)
  qc:                      # a traces dataset fails its detection QC beyond these (docs/detection.md: why these values)
    max_flagged_share: 0.04      # share of events flagged small or near_noise
    max_closure_fraction: 0.05   # a run's outflows + residual against its pour
  # the settings below are the rates detector's; the episode detector's go under `episodes:`
  rate_threshold_sd: 5.0   # a rate peak above this many noise sd is an avalanche
  split_ratio: 0.7         # two rate peaks split when the rate between falls to this fraction
  settling_s: 5.0          # wait after a flow before the balance is read as settled (s)
  min_step_g: 0.05         # smallest avalanche kept (g)

# The likelihood of each series makes the reported fits (fits.csv, the figures, the collapse).
likelihood:
  packing_fraction_sd: stated   # stated: dataset.yaml's value as known, estimated where absent; estimate: always
  run_effects: laplace          # laplace: the run effects' Laplace mode; joint_mode: their joint mode (docs/uncertainty.md)

# Intervals of the paper's least-squares fits (results/tables/fits_two_stage.csv).
uncertainty:
  method: profile       # covariance | bootstrap | profile | emcee (docs/uncertainty.md: the measured trade)
  n_boot: 1000          # bootstrap resamples (whole runs)
  emcee_steps: 2000
  seed: 20121212

collapse:
  alpha: 5.0            # drag coefficient of one cylinder (Albert et al. 1999)
  alpha_sd: 1.0
  scatter: correlated   # the planes' offsets from the line: independent | shared | correlated
  interval: hksj        # the slope's 95% interval: hksj | wald | profile (docs/uncertainty.md: the measured choice)

figures:   # each figure's options, declared (with their defaults) by its module
  fig1:      # the geometry drawn in the set-up schematic
    plane_length_mm: 300
    plane_width_mm: 180
    nail_diameter_mm: 2.0
    nail_spacing_mm: 7.0710678
    nail_height_mm: 35
    tilt_deg: 25

# Compare the results with config/published.yaml and fail when out of tolerance.
# Turn off (--config validate=false) when analysing logs other than the bundled ones.
validate: false
published: ../config/published.yaml

# Build results/manuscript/manuscript.pdf when a TeX engine (latexmk + pdflatex) is present.
manuscript: false

# Forest design scenarios: results/forest/<name>.{json,pdf}
forest:
  reference_grain_diameter_mm: null   # derived from the datasets: Fig. 4's grain size (config/README.md)
  scenarios:
    trunks_rocks:
      description: "0.2 m trunks at 4 m spacing holding 5 cm rocks"
      obstacle_diameter_mm: 200
      spacing_mm: 4000
      grain_diameter_mm: 50
      lattice: square

# Experiment planner: results/planning/<name>.{json,csv,pdf}, the precision a design of runs,
# grain sizes and spacings buys (fast: Fisher information; checked: replicates through the
# reported estimator). Not part of the default build: `snakemake planning` (minutes).
planning:
  seed: 20140110
  chunk_size: 25             # checked replicates per job
  data_check_replicates: 200 # of the datasets' own design, planned where no scenario is named
  scenarios:
    paper:
      description: "the bundled design: 7 grain sizes on the plane without nails and two fakir planes"
      grain_diameters_mm: [0.13, 0.2, 0.33, 0.5, 0.75, 1.0, 1.2]
      planes:
        - {nail_diameter_mm: 2.0, nail_spacing_mm: 14.1421}
        - {nail_diameter_mm: 2.0, nail_spacing_mm: 7.0711}
      runs_per_dataset: 16
      runs_by_grain:             # the two finest grains reach only thick layers: more runs
        - {grain_diameter_mm: 0.13, runs: 24}
        - {grain_diameter_mm: 0.2, runs: 24}
      h0_over_d: [4, 20]
      max_tilt_deg: 45
      angle_resolution_deg: 0.1
      balance_resolution_g: 0.1
      packing_fraction_sd: 0.01
      priors: results            # theta1, theta2, lambda/d_g, slope and tau of results/collapse.json
      target_slope_sd: 0.0636    # half the fitted slope's sd: what halving its interval takes
      target_theta1_sd_deg: 0.1
      check_replicates: 200

# Speed/accuracy study of the uncertainty methods on virtual-bench replicates of known truth.
# Not part of the default build: `snakemake study`. Scale it up on a cluster, e.g.
#   snakemake study --profile profiles/slurm --config study='{n_replicates: 10000}'
study:
  n_replicates: 100          # replicates of the fast methods
  chunk_size: 25             # replicates per job...
  max_chunks: 100            # ...grown so one (method, setting) makes at most this many jobs
  seed: 20120314
  calibration: ../config/bench/paper.yaml
  joint_method: covariance   # the joint fit runs in this method's jobs (its first setting)
  methods:                   # a setting: null, an integer (n_boot / emcee steps), or
    covariance: [null]       # {setting, n_replicates, chunk_size} for a slow one
    profile: [null]
    bootstrap:
      - {setting: 100, n_replicates: 100}
      - {setting: 1000, n_replicates: 6, chunk_size: 2}
    emcee:
      - {setting: 1000, n_replicates: 6, chunk_size: 2}
  estimators:                # every reported number's estimator, scored per design below
    chunk_size: 50
    method: covariance       # interval method of the paper's least-squares fits in the study
  # The designs the estimators are scored on (fakirplane.study.designs): a claim of coverage
  # names the designs it holds on. Each replicate draws its truth around the calibration.
  designs:
    bundled:
      description: "the bundled design: 7 grain sizes, no nails and D = 2 mm at 14.1 and 7.07 mm, 16-24 runs; planes off the line by tau 0.013, a plane's curves correlated 0.5"
      grains: calibration
      planes: calibration
      runs: calibration
      tau: 0.013             # the bundled logs' scatter about the line (their fit: rho = 0.47)
      scatter: correlated
      scatter_correlation: 0.5
      n_replicates: 200
    bundled_independent:
      description: "the bundled design with each curve of a plane off the line on its own (tau 0.013)"
      grains: calibration
      planes: calibration
      runs: calibration
      tau: 0.013
      n_replicates: 200
    bundled_independent_conditioned:
      description: "the same, the bench drawing each stop given the layer's release (a control: no tilting on after a failed release)"
      grains: calibration
      planes: calibration
      runs: calibration
      tau: 0.013
      bench: {release: conditioned}
      n_replicates: 200
    small:
      description: "3 grain sizes, no nails and D = 3 mm at 12 and 24 mm, 7 runs, planes on the line"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      n_replicates: 200
    small_shared:
      description: "the small design, each plane off the line by one offset shared by its curves (tau 0.01)"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      tau: 0.01
      scatter: shared
      n_replicates: 200
    small_4runs:
      description: "the small design with 4 runs a dataset"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 4
      slope: [3.0, 5.0]
      n_replicates: 200
    small_heavy_tails:
      description: "the small design with Student-t trigger noise (3 dof, the same sd)"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {trigger_noise: student_t, trigger_dof: 3}
      n_replicates: 200
    small_unstated_sd:
      description: "the small design, packing-fraction sd 0.003 and not written in dataset.yaml"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {packing_fraction_sd: 0.003, state_packing_fraction_sd: false}
      n_replicates: 200
    # Contaminated logs (bench early_trigger_* and outlier_*): a grid of two shares and two sizes
    # of early triggers, and isolated outlying points of both kinds.
    small_early_5pc_0.75deg:
      description: "the small design, 5 % of the avalanches triggered early by an exponential offset of mean 0.75 deg"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {early_trigger_share: 0.05, early_trigger_mean_deg: 0.75}
      n_replicates: 200
    small_early_5pc_1.5deg:
      description: "the small design, 5 % early triggers of mean 1.5 deg"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {early_trigger_share: 0.05, early_trigger_mean_deg: 1.5}
      n_replicates: 200
    small_early_10pc_0.75deg:
      description: "the small design, 10 % early triggers of mean 0.75 deg"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {early_trigger_share: 0.1, early_trigger_mean_deg: 0.75}
      n_replicates: 200
    small_early_10pc_1.5deg:
      description: "the small design, 10 % early triggers of mean 1.5 deg"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {early_trigger_share: 0.1, early_trigger_mean_deg: 1.5}
      n_replicates: 200
    small_outliers_drained:
      description: "the small design, 5 % of the layers let out early (mean 1.5 deg) and drained completely"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {outlier_share: 0.05, outlier_kind: drained}
      n_replicates: 200
    small_outliers_cap:
      description: "the small design, 5 % of the layers let out early (mean 1.5 deg) losing only their top fifth"
      grains: {n: 3, range_mm: [0.3, 1.2]}
      planes: [{nail_diameter_mm: 3.0, nail_spacing_mm: 12.0}, {nail_diameter_mm: 3.0, nail_spacing_mm: 24.0}]
      runs: 7
      slope: [3.0, 5.0]
      bench: {outlier_share: 0.05, outlier_kind: cap, outlier_cap_fraction: 0.2}
      n_replicates: 200
    tilt_limit:
      description: "3 grain sizes in 0.13-0.5 mm, theta2 above the 45 deg tilt limit (declared), 16 runs"
      grains: {n: 3, range_mm: [0.13, 0.5]}
      planes: calibration
      runs: 16
      n_replicates: 200
    tilt_limit_undeclared:
      description: "the tilt_limit design, its 45 deg limit not written in dataset.yaml (inferred from the logs)"
      grains: {n: 3, range_mm: [0.13, 0.5]}
      planes: calibration
      runs: 16
      bench: {declare_max_tilt: false}
      n_replicates: 200
  # The trace detector's trade (fakirplane.study.detection): every dataset of the calibration
  # recorded as balance traces under each condition (bench trace options, detector settings;
  # the rest at their defaults), detected, scored against the traces' truth and fitted against
  # the same runs' event tables. A condition: {traces: {option: value}, detection: {...}};
  # perfect: true fits the traces' true events instead of the detected ones.
  traces:
    # the rates detector on the bench's own trace model (docs/detection.md, "The trade")
    default: {detection: {method: rates}}
    perfect_detection: {perfect: true, detection: {method: rates}}   # a control: the fits of the traces' own true events
    rate_2hz: {traces: {sampling_hz: 2}, detection: {method: rates}}
    rate_5hz: {traces: {sampling_hz: 5}, detection: {method: rates}}
    rate_20hz: {traces: {sampling_hz: 20}, detection: {method: rates}}
    noise_0.02g: {traces: {balance_noise_g: 0.02}, detection: {method: rates}}
    noise_0.1g: {traces: {balance_noise_g: 0.1}, detection: {method: rates}}
    noise_0.2g: {traces: {balance_noise_g: 0.2}, detection: {method: rates}}
    threshold_4sd: {detection: {method: rates, rate_threshold_sd: 4}}
    threshold_6sd: {detection: {method: rates, rate_threshold_sd: 6}}
    threshold_9sd: {detection: {method: rates, rate_threshold_sd: 9}}
    settling_2s: {detection: {method: rates, settling_s: 2}}
    settling_10s: {detection: {method: rates, settling_s: 10}}
    slow_pan_3s: {traces: {settling_time_s: 3}, detection: {method: rates}}
    slow_pan_3s_settling_10s: {traces: {settling_time_s: 3}, detection: {method: rates, settling_s: 10}}
    noise_0.2g_threshold_8sd: {traces: {balance_noise_g: 0.2}, detection: {method: rates, rate_threshold_sd: 8}}
    rate_2hz_window_1.5s: {traces: {sampling_hz: 2}, detection: {method: rates, rate_window_s: 1.5}}
    tilt_log_1hz: {traces: {tilt_log_hz: 1}, detection: {method: rates}}   # the inclinometer's own log at 1 Hz, interpolated
    tilt_on_during_flow: {traces: {tilt_hold_s: 0}, detection: {method: rates}}   # the motor tilts on while the plane flows
    tilt_on_during_flow_perfect: {traces: {tilt_hold_s: 0}, perfect: true, detection: {method: rates}}   # its control
    # the bench's family (bench.trace_features): per dataset, these features on, their
    # parameters drawn at random (seeded by the condition's seed and the dataset's)
    family_front_tail_s1: {family: {features: [front, tail], seed: 1}}
    family_pan_filter_impact_s1: {family: {features: [pan, filter, impact], seed: 1}}
    family_vibration_clumps_s1: {family: {features: [vibration, clumps], seed: 1}}
    family_drift_bumps_s1: {family: {features: [drift, bumps], seed: 1}}
    family_jitter_watch_s1: {family: {features: [jitter, watch], seed: 1}}
    family_tilts_on_s1: {family: {features: [front, tail, tilts_on], seed: 1}}
    family_quiet_s1: {traces: {balance_noise_g: 0.03, flicker_noise_g: 0.03}, family: {features: [front, tail, pan, filter], seed: 1}}
    family_noisy_s1: {traces: {balance_noise_g: 0.08, flicker_noise_g: 0.08}, family: {features: [front, tail, pan, filter], seed: 1}}
    family_all_watch_s1: {family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, watch], seed: 1}}
    family_all_tilts_on_s1: {family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, tilts_on], seed: 1}}
    family_all_watch_s1_rates: {detection: {method: rates}, family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, watch], seed: 1}}
    family_all_tilts_on_s1_rates: {detection: {method: rates}, family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, tilts_on], seed: 1}}
    family_front_tail_s2: {family: {features: [front, tail], seed: 2}}
    family_pan_filter_impact_s2: {family: {features: [pan, filter, impact], seed: 2}}
    family_vibration_clumps_s2: {family: {features: [vibration, clumps], seed: 2}}
    family_drift_bumps_s2: {family: {features: [drift, bumps], seed: 2}}
    family_jitter_watch_s2: {family: {features: [jitter, watch], seed: 2}}
    family_tilts_on_s2: {family: {features: [front, tail, tilts_on], seed: 2}}
    family_quiet_s2: {traces: {balance_noise_g: 0.03, flicker_noise_g: 0.03}, family: {features: [front, tail, pan, filter], seed: 2}}
    family_noisy_s2: {traces: {balance_noise_g: 0.08, flicker_noise_g: 0.08}, family: {features: [front, tail, pan, filter], seed: 2}}
    family_all_watch_s2: {family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, watch], seed: 2}}
    family_all_tilts_on_s2: {family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, tilts_on], seed: 2}}
    family_all_watch_s2_rates: {detection: {method: rates}, family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, watch], seed: 2}}
    family_all_tilts_on_s2_rates: {detection: {method: rates}, family: {features: [front, tail, impact, pan, filter, noise, vibration, clumps, drift, bumps, jitter, tilts_on], seed: 2}}
