"""Table contracts: the columns, types and number format of every table the pipeline writes.

Each table is defined once, here (the study's and the planner's in ``contracts.study``, read
from here too), and that definition is used both to write it (column order,
float format) and to read it back (required columns, text columns). Numbers are written with
``float_format``; analysis tables keep 10 significant digits, the tables of plotted numbers and
of Monte-Carlo scores 6 (their own noise is far larger), so identical data give identical bytes.

No pandas at import time: the workflow reads this module while it builds its job graph.
"""

from __future__ import annotations

from .base import (  # noqa: F401 (the contracts' form, read from here)
    ANALYSIS_DIGITS,
    FLOAT_FORMAT,
    JSON_DIGITS,
    PLOTTED_DIGITS,
    PLOTTED_FLOAT_FORMAT,
    Table,
)
from .study import (  # noqa: F401 (the study's and the planner's tables, in contracts/study.py)
    COLLAPSE_ESTIMATORS,
    CONTAMINATION_CHOICE,
    JOINT_VS_TWO_STAGE,
    PLANNING_PRECISION,
    PLANNING_RECORDS,
    SPEED_ACCURACY,
    STUDY_RECORDS,
)

# A traces dataset's detected avalanches (results/series/<series>/detected/<dataset>/): every
# event's onset, settled mass and sd, the flags of the unsure ones; and the run summary, with
# the closure of the outflows and the residual against the pour.
DETECTIONS = Table(
    "detections",
    (
        "run",
        "avalanche",
        "onset_time_s",
        "onset_angle_deg",
        "mass_g",
        "mass_sd_g",
        "peak_rate_g_s",
        "plateau_s",
        "flags",
    ),
    text_columns=("flags",),
)
TRACE_RUNS = Table(
    "trace_runs",
    (
        "run",
        "n_events",
        "n_unsure",
        "pour_mass_g",
        "outflow_g",
        "residual_mass_g",
        "closure_g",
        "closure_fraction",
        "noise_sd_g",
        "drift_g_per_min",
        "sampling_hz",
    ),
)


# The trace detector's trade (results/benchmarks/detection_trade.csv): per condition, the
# detection scored against the traces' truth, its cost, and the shift of the reported fits
# from the same runs' event tables (in units of their 95 % interval width).
DETECTION_TRADE = Table(
    "detection_trade",
    (
        "condition",
        "changed",
        "true_events",
        "missed",
        "false",
        "missed_false_fraction",
        "angle_bias_deg",
        "angle_sd_deg",
        "mass_bias_g",
        "mass_rmse_g",
        "mass_coverage95",
        "detect_seconds_per_run",
        "theta1_shift_median",
        "theta1_shift_max",
        "theta2_shift_median",
        "theta2_shift_max",
        "lambda_shift_median",
        "lambda_shift_max",
        "slope_shift",
        "slope_events",
        "slope_traces",
        # the same shifts against the fits of the traces' true events (the same metadata): the
        # detector's own part of the shifts above
        "theta1_shift_own_max",
        "theta2_shift_own_max",
        "lambda_shift_own_max",
        "slope_shift_own",
    ),
    text_columns=("condition", "changed"),
)


# The raw log avalanches.csv (raw_data/README.md): these columns in any order, then any others.
RAW_EVENTS = Table(
    "avalanches", ("run", "event", "angle_deg", "mass_g"), text_columns=("event",), open_ended=True
)

POINTS = Table(
    "points",
    (
        "dataset",
        "run",
        "avalanche",
        "curve",
        "angle_deg",
        "h_mm",
        "h_sd_mm",
        "h_over_d",
        "h_over_d_sd",
        # The relative sd of h shared by every point of the run (science.thickness.weighings).
        "h_rel_sd_run",
        # The probability that the point is contaminated (an early trigger, a layer let out
        # early), by the series' likelihood (science.likelihood.contamination); NaN before it.
        "outlier_probability",
    ),
    text_columns=("dataset", "curve"),
    open_ended=True,
)

# The column the fits stage adds to the points table: each point's influence on its curve's
# theta1, (theta1 without the point - theta1) / sd(theta1) (science.likelihood.influence).
POINT_INFLUENCE = "theta1_influence_sd"

# The mass balance of each run (science.thickness.weighings), then how the run ended
# (science.likelihood.censoring).
QC_MASS_BALANCE = (
    "dataset",
    "run",
    "poured_g",
    "outflow_g",
    "residual_g",
    "closure_fraction",
    "status",
    "message",
)
# How each run ended (science.likelihood.censoring): the layer left, the angle the tilt reached, the
# tilt's limit, whether the run stopped at it, and where the limit came from (declared in
# dataset.yaml, inferred from the logs, or none).
RUN_ENDS = ("h_residual_mm", "angle_reached_deg", "max_tilt_deg", "run_end", "tilt_limit_source")
QC = Table(
    "qc",
    (*QC_MASS_BALANCE, *RUN_ENDS),
    text_columns=("dataset", "status", "message", "run_end", "tilt_limit_source"),
)

# The fit columns every consumer needs; the diagnostics after them are written when present.
FITS = Table(
    "fits",
    (
        "dataset",
        "curve",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "theta1_deg",
        "theta1_lo_deg",
        "theta1_hi_deg",
        "theta2_deg",
        "theta2_lo_deg",
        "theta2_hi_deg",
        "lambda_mm",
        "lambda_lo_mm",
        "lambda_hi_mm",
        "fixed",
        "identified",
        "n_points",
    ),
    text_columns=(
        "dataset",
        "curve",
        "fixed",
        "reference_dataset",
        "reasons",
        "law",
        "method",
        "tilt_limit_source",
        "bound_reason",
        "influential_points",
        "detection_qc",
        "detection_lag_source",
        "detection_qc_reasons",
    ),
    open_ended=True,
    flag_columns=("identified", "is_fakir", "at_bound"),
)
# The detection QC of a fit group's datasets given as balance traces (science.detection.qc,
# group_detection_qc), carried on each of its rows after the diagnostics: the verdict (pass,
# fail, or "not applicable" for event tables, whose numbers here are then empty), the share of
# events flagged small or near_noise, the worst run closure against runs.csv, the balance lag
# taken off the onsets (s) and where it came from (declared, estimated, configured, none), and
# the reasons of a failure (empty when it passed).
FITS_DETECTION_QC = (
    "detection_qc",
    "detection_flagged_share",
    "detection_worst_closure_fraction",
    "detection_lag_s",
    "detection_lag_source",
    "detection_qc_reasons",
)
# The paper's least-squares fits, beside the reported ones: the same columns.
FITS_TWO_STAGE = Table(
    "fits_two_stage",
    FITS.columns,
    FITS.text_columns,
    FITS.float_format,
    open_ended=True,
    flag_columns=FITS.flag_columns,
)
FITS_DIAGNOSTICS = (
    "law",
    "method",
    "n_runs",
    # Stop points of layers that drained (h = 0): not points of the curve, left out of the fit.
    "n_drained",
    # The tilt limit the likelihood's censoring used, and where it came from (declared in
    # dataset.yaml, inferred from the logs, or none: science.likelihood.censoring).
    "tilt_limit_source",
    "tilt_limit_deg",
    "residual_sd_deg",
    "chisqr",
    "aic",
    "bic",
    "theta1_sd_deg",
    "theta2_sd_deg",
    "log_lambda_sd",
    "corr_theta2_log_lambda",
    "corr_theta1_theta2",
    "corr_theta1_log_lambda",
    "theta1_fit_sd_deg",
    # The curve's estimated share of contaminated points (the series' likelihood).
    "contamination_share",
    "dtheta1_dtheta2",
    "dtheta1_dlog_lambda",
    "reference_uncertainty_included",
    "reference_dataset",
    "is_fakir",
    "at_bound",  # a value at a bound of its search, and which (science.likelihood.bounds)
    "bound_reason",
    # its points' largest |influence| on theta1 and those above it (science.likelihood.influence)
    "point_influence_max_sd",
    "influential_points",
)

COLLAPSE_POINTS = Table(
    "collapse_points",
    (
        "dataset",
        "reference_dataset",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "curve",
        "tan_theta1",
        "tan_theta1_sd",
        "tan_theta1_inf",
        "tan_theta1_inf_sd",
        "delta_tan_theta1",
        "delta_tan_theta1_sd",
        "delta_sd_method",
        "x_D_dg_over_spacing2",
        "identified",
        # The slope's change when the row's plane is left out, in the sd of that refit
        # (science.collapse.influence); empty for a row outside the fit.
        "slope_change_sd_left_out",
        # Why a point is not identified (its fit's reasons, or its bottom reference's): the
        # collapse leaves it out and names it with this.
        "reasons",
    ),
    text_columns=("dataset", "reference_dataset", "curve", "delta_sd_method", "reasons"),
    flag_columns=("identified",),
)

CRITICAL_HEIGHT = Table(
    "critical_height",
    (
        "dataset",
        "reference_dataset",
        "curve",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "tan_theta1",
        "tan_theta2",
        "spacing2_over_D_dg",
        "alpha",
        # The exact crossover of eq. (5) (science.collapse.critical), empty where there is none.
        "h_c_over_d",
        "h_c_over_d_lo",
        "h_c_over_d_hi",
        "h_c_mm",
        "delta_tan_theta1",
        "lambda_mm",
        # (tan theta2 - tan theta1) / delta_tan_theta1 = 1 + h_c / lambda where > 1
        "bottom_to_forest_ratio",
        "crossover",
        "h_c_lo_mm",
        "h_c_hi_mm",
        # Eq. (6), the paper's scaling, without an interval.
        "h_c_scaling_over_d",
    ),
    text_columns=("dataset", "reference_dataset", "curve"),
    flag_columns=("crossover",),
)

MODEL_COMPARISON = Table(
    "model_comparison",
    (
        "dataset",
        "curve",
        "law",
        "n_points",
        "chisqr",
        "aic",
        "bic",
        "delta_aic",
        "delta_bic",
        "akaike_weight",
        "preferred",
        "identified",
    ),
    text_columns=("dataset", "curve", "law"),
    flag_columns=(
        "preferred",
        "identified",
    ),
)

MODEL_RESIDUALS = Table(
    "model_residuals",
    ("dataset", "curve", "law", "run", "h_mm", "angle_deg", "residual_deg"),
    text_columns=("dataset", "curve", "law"),
)

DATASETS = Table(
    "datasets",
    (
        "dataset",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "material",
        "description",
        "synthetic",
        "generator",
        "generator_version",
        "seed",
        "n_runs",
        "n_avalanches",
        "dataset_yaml_sha256",
        "avalanches_csv_sha256",
    ),
    text_columns=(
        "dataset",
        "material",
        "description",
        "generator",
        "generator_version",
        "dataset_yaml_sha256",
        "avalanches_csv_sha256",
    ),
    flag_columns=("synthetic",),
)

VALIDATION = Table(
    "validation",
    (
        "quantity",
        "source",
        "unit",
        "published",
        "reproduced",
        "ci_lo",
        "ci_hi",
        "tolerance",
        "pass",
        # The same number by the paper's procedure (least-squares fits, weighted collapse).
        "paper_method",
        "paper_method_pass",
    ),
    text_columns=("quantity", "source", "unit"),
    flag_columns=(
        "pass",
        "paper_method_pass",
    ),
)

# The numbers behind a figure, one row per plotted value (see fakirplane.report).
FIGURE_DATA = Table(
    "figure_data",
    (
        "panel",
        "series",
        "kind",
        "dataset",
        "curve",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "method",
        "setting",
        "parameter",
        "identified",
        "x_quantity",
        "x",
        "x_lo",
        "x_hi",
        "y_quantity",
        "y",
        "y_lo",
        "y_hi",
    ),
    text_columns=(
        "panel",
        "series",
        "kind",
        "dataset",
        "curve",
        "method",
        "setting",
        "parameter",
        "x_quantity",
        "y_quantity",
    ),
    float_format=PLOTTED_FLOAT_FORMAT,
    flag_columns=("identified",),
)

# Fig. 8 (a forest scenario): h/d_g against theta without and with the forest, per curve.
FOREST_FIGURE_DATA = Table(
    "forest_figure_data",
    ("curve", "h_over_d", "theta_without_forest_deg", "theta_with_forest_deg"),
    text_columns=("curve",),
    float_format=PLOTTED_FLOAT_FORMAT,
)
