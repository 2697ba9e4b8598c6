$schema: "https://json-schema.org/draft/2020-12/schema"
title: fakirplane dataset metadata
description: >-
  raw_data/<dataset_id>/dataset.yaml: what was poured on which plane. Lengths in mm, masses in g,
  densities in kg/m^3, angles in degrees. Physical ranges are deliberately wide: they catch unit
  slips (metres for millimetres, g/cm^3 for kg/m^3), not unusual experiments. Checks that involve
  two keys (nail spacing against nail diameter; synthetic data naming their generator) are made
  by fakirplane.io.metadata.parse_metadata as well, with fuller messages.
type: object
additionalProperties: false
required:
  - description
  - material
  - grain_diameter_mm
  - grain_density_kg_m3
  - packing_fraction
  - plane_length_mm
  - plane_width_mm
properties:
  # --- what and which grains -------------------------------------------------------------
  description:
    type: string
    minLength: 1
    description: free text saying what the dataset is
  material:
    type: string
    minLength: 1
    description: the grains, e.g. "glass beads"
  grain_diameter_mm:
    type: number
    minimum: 0.01
    maximum: 20
    description: mean grain diameter d_g in mm (0.01 to 20 mm)
  grain_diameter_sd_mm:
    type: number
    minimum: 0
    maximum: 20
    description: standard deviation of the grain-size distribution in mm
  grain_density_kg_m3:
    type: number
    minimum: 100
    maximum: 25000
    description: density of the grain material rho in kg/m^3 (glass is about 2500)
  packing_fraction:
    type: number
    minimum: 0.4
    maximum: 0.74
    description: solid fraction phi of the layer, between random loose (0.4) and FCC (0.74)
  packing_fraction_sd:
    type: number
    minimum: 0
    maximum: 0.2
    description: >-
      run-to-run sd of the packing fraction (same units as packing_fraction), taken as known;
      optional: where absent it is estimated from the between-run scatter of the logs' points
      (one value for the datasets of a grain size that do not state it), and the results say so
  # --- the plane -------------------------------------------------------------------------
  plane_length_mm:
    type: number
    exclusiveMinimum: 0
    maximum: 100000
    description: plane length L along the slope in mm
  plane_width_mm:
    type: number
    exclusiveMinimum: 0
    maximum: 100000
    description: plane width l across the slope in mm
  plane_surface:
    type: string
    description: the rough bottom, e.g. "velvet cloth"
  nail_diameter_mm:
    type: [number, "null"]
    exclusiveMinimum: 0
    maximum: 1000
    default: null
    description: nail (pillar) diameter D in mm; null or absent for a plane without nails
  nail_spacing_mm:
    type: [number, "null"]
    exclusiveMinimum: 0
    maximum: 100000
    default: null
    description: >-
      distance Delta between nearest-neighbour nails of the square lattice in mm; null or absent
      for a plane without nails (spacing = infinity)
  nail_height_mm:
    type: [number, "null"]
    exclusiveMinimum: 0
    maximum: 10000
    description: nail height above the plane in mm (35 mm in the original experiment)
  nail_lattice:
    type: string
    enum: [square]
    description: lattice of the nails; the model (eq. 3) assumes a square lattice
  # --- instruments -----------------------------------------------------------------------
  balance_resolution_g:
    type: number
    exclusiveMinimum: 0
    maximum: 1000
    default: 0.1
    description: resolution (last digit) of the balance in g
  angle_resolution_deg:
    type: number
    exclusiveMinimum: 0
    maximum: 5
    default: 0.1
    description: resolution of the angle reading in degrees
  balance_lag_s:
    type: number
    minimum: 0
    maximum: 10
    description: >-
      traces only: how late the balance shows an outflow (its firmware filter's half window
      plus the pan's delay), taken off the detected onsets; absent: 0
  balance_range_g:
    type: number
    exclusiveMinimum: 0
    description: "traces only: the balance's largest reading; a reading beyond it is refused"
  max_tilt_deg:
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 90
    description: >-
      largest tilt of the plane in degrees; a run whose residual row carries this angle ended
      with the layer still at rest there (censored: its start angle lies above the limit).
      Optional: without it the limit is read from the runs where they show one (the runs tilted
      on past their last avalanche with a layer at rest mostly stopping at one highest angle);
      where they do not, the fits cannot tell censored runs and the QC table warns
  # --- provenance ------------------------------------------------------------------------
  synthetic:
    type: boolean
    default: false
    description: true for logs made by a simulator rather than measured
  generator:
    type: string
    minLength: 1
    description: program that made synthetic logs, e.g. "fakirplane.bench"
  generator_version:
    type: string
    minLength: 1
    description: version of that program, quoted, e.g. "0.1.0"
  seed:
    type: integer
    minimum: 0
    description: random seed the generator was run with
  generator_parameters:
    type: string
    description: parameter file the generator was run with, e.g. config/bench/calibration.yaml
  spill_note:
    type: string
    description: how grains lost outside the collecting box were handled
  operator:
    type: string
    description: who made the measurements
  laboratory:
    type: string
    description: where the measurements were made
  date:
    type: string
    description: date of the measurements (ISO 8601, e.g. 2012-03-01)
  source:
    type: string
    description: where the logs come from (publication, DOI, lab notebook)
  reference:
    type: string
    description: publication the data belong to
  license:
    type: string
    description: licence of the data, e.g. CC-BY-4.0
  notes:
    type: string
    description: anything else worth knowing
allOf:
  - if:
      properties:
        synthetic: {const: true}
      required: [synthetic]
    then:
      required: [generator, generator_version, seed]
