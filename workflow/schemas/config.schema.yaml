$schema: "https://json-schema.org/draft/2020-12/schema"
title: fakirplane configuration
description: >-
  Configuration of the fakirplane workflow (config/config.yaml); see config/README.md. A key
  left out takes its default here (Snakemake's validate sets them), so a project of one's own
  needs to name only what differs. Paths are relative to the working directory of the run.
type: object
additionalProperties: false
$defs:
  prior_curve:
    description: bottom-curve priors of one curve (each key optional when fitted results exist)
    type: object
    additionalProperties: false
    properties:
      theta1_deg: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
      theta2_deg: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
      lambda_over_d: {type: number, exclusiveMinimum: 0}
  flag:
    description: a yes/no switch; "true"/"false" strings come from --config on the command line
    anyOf:
      - type: boolean
      - type: string
        enum: ["true", "false", "True", "False", "yes", "no"]
properties:
  raw_data:
    type: string
    minLength: 1
    description: folder holding one sub-folder per dataset
    default: raw_data
  include:
    type: array
    items: {type: string}
    default: []
  exclude:
    type: array
    items: {type: string}
    default: []
  pool_duplicates:
    $ref: "#/$defs/flag"
    default: false
  law:
    type: string
    enum: [hyperbolic, exponential]
    default: hyperbolic
  mass_balance:
    type: object
    additionalProperties: false
    default: {}
    properties:
      warn_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.01}
      error_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.05}
  detection:
    type: object
    additionalProperties: false
    default: {}
    description: >-
      how the avalanches of a dataset given as balance traces are found; a key left out takes
      its default from science/detection/choice.py (method, flagged), science/detection/
      episodes.py (EpisodeSettings) and science/detection/detector.py (DetectorSettings), the one homes of
      these defaults (docs/detection.md lists them)
    properties:
      method: {enum: [episodes, rates], description: "episodes: an avalanche is one flow episode; rates: rate peaks and plateau steps (the earlier detector)"}
      flagged: {enum: [keep, merge, drop], description: "what the fits' event table does with events flagged small or near_noise: keep them, merge their mass into the avalanche before, or drop them"}
      estimate_lag: {type: boolean, description: "estimate the balance's lag from the traces when dataset.yaml declares no balance_lag_s (science/detection/lag.py; measured not to pay on the bench's family, docs/detection.md: off)"}
      qc:
        type: object
        additionalProperties: false
        description: the detection QC's thresholds (science/detection/qc.py QC_DEFAULTS, their one home; docs/detection.md says why these values)
        properties:
          max_flagged_share: {type: number, exclusiveMinimum: 0, maximum: 1, description: "a dataset with a larger share of events flagged small or near_noise fails (default 0.04)"}
          max_closure_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, description: "a dataset with a run whose detected outflows and residual miss its pour by more than this fraction fails (default 0.05)"}
      episodes:
        type: object
        description: the episode detector's settings (EpisodeSettings; checked there)
      spike_window_samples: {type: integer, minimum: 1, maximum: 51, description: running median against impact spikes (samples; odd)}
      rate_window_s: {type: number, exclusiveMinimum: 0, description: window of the outflow rate (s)}
      rate_threshold_sd: {type: number, exclusiveMinimum: 0, description: a rate peak above this many noise sd is an avalanche}
      split_ratio: {type: number, exclusiveMinimum: 0, maximum: 1, description: two rate peaks are two avalanches when the rate between them falls to this fraction of the smaller}
      step_window_s: {type: number, exclusiveMinimum: 0, description: window of the plateau-step statistic for small avalanches (s)}
      step_threshold_sd: {type: number, exclusiveMinimum: 0, description: a plateau step above this many of its noise sd is a small avalanche}
      min_step_g: {type: number, minimum: 0, description: smallest avalanche mass kept (g)}
      settling_s: {type: number, minimum: 0, description: time after a flow ends before the balance is read as settled (s)}
      level_window_s: {type: number, exclusiveMinimum: 0, description: longest stretch of a plateau averaged for its level (s)}
      min_plateau_s: {type: number, exclusiveMinimum: 0, description: a shorter settled plateau is not settled (s)}
      onset_window_s: {type: number, exclusiveMinimum: 0, description: reading before a rate peak fitted for the onset (s)}
      rise_window_s: {type: number, exclusiveMinimum: 0, description: a rate peak reached more slowly than this is no avalanche front (s)}
      tail_fraction: {type: number, minimum: 0, maximum: 1, description: after a flow a new rate peak must exceed this fraction of its peak, fading over settling_s}
  likelihood:
    type: object
    additionalProperties: false
    default: {}
    description: the likelihood of each series, which makes the reported fits
    properties:
      packing_fraction_sd:
        type: string
        enum: [stated, estimate]
        default: stated
        description: >-
          stated: a packing_fraction_sd written in dataset.yaml is taken as known, and estimated
          from the logs where none is written; estimate: estimated from the logs always
      run_effects:
        type: string
        enum: [laplace, joint_mode]
        default: laplace
        description: >-
          how the runs' shared thickness factors are integrated out: laplace, the mode of their
          Laplace approximation (the joint mode plus half the sum of the log curvatures); joint_mode,
          their joint mode with the parameters (the term left out, theta2 biased high)
  uncertainty:
    type: object
    additionalProperties: false
    default: {}
    description: the intervals of the paper's least-squares fits (fits_two_stage.csv)
    properties:
      method: {type: string, enum: [covariance, bootstrap, profile, emcee], default: profile}
      n_boot: {type: integer, minimum: 10, default: 1000}
      emcee_steps: {type: integer, minimum: 100, default: 2000}
      seed: {type: integer, minimum: 0, default: 20121212}
  collapse:
    type: object
    additionalProperties: false
    default: {}
    properties:
      alpha:
        {type: number, exclusiveMinimum: 0, default: 5.0, description: dimensionless drag coefficient}
      alpha_sd: {type: number, minimum: 0, default: 1.0}
      scatter:
        type: string
        enum: [independent, shared, correlated]
        default: correlated
        description: >-
          the planes' offsets from the collapse line: each curve its own, one per plane shared by
          its curves, or correlated between a plane's curves (rho estimated)
      interval:
        type: string
        enum: [hksj, wald, profile]
        default: hksj
        description: >-
          the collapse slope's 95 % interval: Hartung-Knapp-Sidik-Jonkman (t with planes - 1
          degrees of freedom), normal, or the likelihood profile
  figures:
    type: object
    default: {}
    additionalProperties: {type: object}
    description: >-
      each figure's options under its name; the figure's module declares them with their defaults
      and the workflow checks them (config/README.md lists them)
  validate:
    $ref: "#/$defs/flag"
    description: compare the results with the numbers of `published`; fail when one is out of tolerance
    default: false
  published:
    type: string
    minLength: 1
    description: >-
      the validation file (format of config/published.yaml); left out, the workflow's own
      config/published.yaml (the paper's numbers)
  manuscript:
    $ref: "#/$defs/flag"
    default: true
  forest:
    type: object
    additionalProperties: false
    default: {}
    properties:
      reference_grain_diameter_mm:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: >-
          the grain size whose fits without nails describe the scenarios' material; null: the
          grain size without nails with the most fakir planes (domain.shown_grain_mm)
      scenarios:
        type: object
        default:
          trunks_rocks:
            description: "0.2 m trunks at 4 m spacing holding 5 cm rocks"
            obstacle_diameter_mm: 200
            spacing_mm: 4000
            grain_diameter_mm: 50
            lattice: square
        additionalProperties:
          type: object
          additionalProperties: false
          required: [obstacle_diameter_mm, spacing_mm, grain_diameter_mm]
          properties:
            description: {type: string}
            obstacle_diameter_mm: {type: number, exclusiveMinimum: 0}
            spacing_mm: {type: number, exclusiveMinimum: 0}
            grain_diameter_mm: {type: number, exclusiveMinimum: 0}
            lattice: {type: string, enum: [square, triangular], default: square}
  planning:
    type: object
    default: {}
    description: >-
      the experiment planner's scenarios (target `planning`); each scenario's values are checked
      in full by fakirplane.study.design.check_design, which names the key of every problem
    additionalProperties: false
    properties:
      seed: {type: integer, minimum: 0, default: 20140110}
      chunk_size:
        {type: integer, minimum: 1, default: 25, description: checked replicates per job}
      data_check_replicates:
        type: integer
        minimum: 0
        default: 200
        description: >-
          checked replicates of the plan of the datasets' own design (a config without
          scenarios; 0: the fast answer only)
      scenarios:
        type: object
        additionalProperties:
          type: object
          additionalProperties: false
          required: [grain_diameters_mm, runs_per_dataset]
          properties:
            description: {type: string}
            grain_diameters_mm:
              type: array
              minItems: 1
              items: {type: number, exclusiveMinimum: 0}
            planes:
              type: array
              items:
                type: object
                additionalProperties: false
                required: [nail_diameter_mm, nail_spacing_mm]
                properties:
                  nail_diameter_mm: {type: number, exclusiveMinimum: 0}
                  nail_spacing_mm: {type: number, exclusiveMinimum: 0}
            runs_per_dataset: {type: integer, minimum: 1}
            runs_by_grain:
              type: array
              items:
                type: object
                additionalProperties: false
                required: [grain_diameter_mm, runs]
                properties:
                  grain_diameter_mm: {type: number, exclusiveMinimum: 0}
                  runs: {type: integer, minimum: 1}
            h0_over_d:
              type: array
              minItems: 2
              maxItems: 2
              items: {type: number, exclusiveMinimum: 0}
            max_tilt_deg: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
            angle_resolution_deg: {type: number, exclusiveMinimum: 0}
            balance_resolution_g: {type: number, exclusiveMinimum: 0}
            packing_fraction_sd: {type: number, minimum: 0}
            trigger_sd_deg: {type: number, minimum: 0, description: angle scatter of a start}
            stop_sd_deg: {type: number, minimum: 0, description: angle scatter of a stop}
            priors:
              description: "'results' (results/collapse.json), or values that override it"
              anyOf:
                - {type: string, enum: [results]}
                - type: object
                  additionalProperties: false
                  properties:
                    start: {$ref: "#/$defs/prior_curve"}
                    stop: {$ref: "#/$defs/prior_curve"}
                    collapse_slope: {type: number, exclusiveMinimum: 0}
                    tau: {type: number, minimum: 0}
            target_slope_sd: {type: number, exclusiveMinimum: 0}
            target_theta1_sd_deg: {type: number, exclusiveMinimum: 0}
            check_replicates: {type: integer, minimum: 0}
            check_runs:
              type: array
              items: {type: integer, minimum: 1}
  study:
    type: object
    description: >-
      speed/accuracy study (target `study`); its keys are checked by fakirplane.study.study_plan,
      which also accepts the strings that nested --config values arrive as
    additionalProperties: false
    properties:
      n_replicates: {type: [integer, string]}
      chunk_size: {type: [integer, string]}
      max_chunks: {type: [integer, string]}
      seed: {type: [integer, string]}
      calibration: {type: string}
      joint_method: {type: string}
      methods: {type: [object, string]}
      estimators:
        type: [object, string]
        description: >-
          the estimator study: chunk_size (replicates per job) and method (the interval method
          of the paper's least-squares fits)
      designs:
        type: [object, string]
        description: >-
          the designs the estimators are scored on, by name: each a bench design plus noise
          options (fakirplane.study.designs: grains, planes, runs, slope, tau, scatter,
          scatter_correlation, bench, n_replicates, description)
      traces:
        type: [object, string]
        description: >-
          the trace detector's trade, by condition name: each {traces: bench trace options,
          detection: detector settings} (fakirplane.study.detection.trace_conditions)
