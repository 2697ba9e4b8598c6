"""The contracts of the study's and the planner's tables (results/benchmarks/, results/planning/).

Re-exported by ``fakirplane.contracts``, the one place the rest of the code reads them from.
"""

from __future__ import annotations

from .base import PLOTTED_FLOAT_FORMAT, Table

# The speed/accuracy study: raw estimate records (one chunk job each) and the scored tables.
STUDY_RECORDS = Table(
    "study_records",
    (
        "replicate",
        "estimator",
        "method",
        "setting",
        "parameter",
        "dataset",
        "curve",
        "grain_diameter_mm",
        "truth",
        "estimate",
        "lo",
        "hi",
        "identified",
        "seconds",
        "n_datasets",
        "slope_crlb_sd",
        "error",
        "tau",
        "sd",
        "design",
    ),
    text_columns=(
        "estimator",
        "method",
        "setting",
        "parameter",
        "dataset",
        "curve",
        "error",
        "design",
    ),
    flag_columns=("identified",),
)

SPEED_ACCURACY = Table(
    "speed_accuracy",
    (
        "method",
        "setting",
        "default",
        "parameter",
        "seconds_per_dataset",
        "bias",
        "rmse",
        "coverage95",
        "ci_width",
        "n_replicates",
        "n_estimates",
        "n_with_ci",
        "n_failed",
        "coverage95_lo",
        "coverage95_hi",
        "rel_rmse",
        "crlb_sd",
        "efficiency_crlb",
    ),
    text_columns=("method", "setting", "parameter"),
    float_format=PLOTTED_FLOAT_FORMAT,
)

# The estimators of every reported number scored on bench replicates, per design (study.designs).
COLLAPSE_ESTIMATORS = Table(
    "collapse_estimators",
    (
        "design",
        "estimator",
        "setting",
        "parameter",
        "curve",
        "reported",
        "tau",
        "n_failed",
        "n_replicates",
        "n_estimates",
        "bias",
        "bias_se",
        "rmse",
        "coverage95",
        "coverage95_lo",
        "coverage95_hi",
        # root mean square of the reported sds over the sd of the errors
        "sd_over_spread",
        "efficiency_crlb_mse",
        "seconds_per_replicate",
    ),
    text_columns=("design", "estimator", "setting", "parameter", "curve"),
    float_format=PLOTTED_FLOAT_FORMAT,
)
# The likelihood with its mixture per point against its curves' terms alone, on the same
# replicates (benchmarks/contamination_choice.py): the estimator scores per variant, and the
# mixture's MSE efficiency (MSE without / MSE with).
CONTAMINATION_CHOICE = Table(
    "contamination_choice",
    (
        "design",
        "variant",
        *(
            c
            for c in COLLAPSE_ESTIMATORS.columns
            if c not in ("design", "estimator", "setting", "reported", "tau", "efficiency_crlb_mse")
        ),
        "mse_efficiency",
    ),
    text_columns=("design", "variant", "parameter", "curve"),
    float_format=PLOTTED_FLOAT_FORMAT,
)

JOINT_VS_TWO_STAGE = Table(
    "joint_vs_two_stage",
    (
        "parameter",
        "rmse_joint",
        "rmse_two_stage",
        "rmse_ratio_joint_over_two_stage",
        "n_replicates",
        "n_estimates",
        "bias_joint",
        "bias_two_stage",
        "coverage95_joint",
        "coverage95_two_stage",
        "ci_width_joint",
        "ci_width_two_stage",
        "efficiency_crlb_joint",
        "efficiency_crlb_two_stage",
        "crlb_sd",
        "seconds_per_dataset_joint",
        "seconds_per_dataset_two_stage",
        "two_stage_method",
    ),
    text_columns=("parameter", "two_stage_method"),
    float_format=PLOTTED_FLOAT_FORMAT,
)

# The planner's checked answer: one row per (replicate, scored quantity) of a design simulated
# and analysed by the reported estimator (study.design_check), and the precision table of a
# plan (study.planning): the fast answer's sd beside the replicates' RMSE.
PLANNING_RECORDS = Table(
    "planning_records",
    (
        "replicate",
        "runs_per_dataset",
        "quantity",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "curve",
        "truth",
        "estimate",
        "sd",
        "seconds",
        "error",
    ),
    text_columns=("quantity", "curve", "error"),
)

PLANNING_PRECISION = Table(
    "planning_precision",
    (
        "quantity",
        "grain_diameter_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "curve",
        "prior",
        "predicted_sd",
        "identified",
        "reason",
        "runs_per_dataset",
        "n_replicates",
        "rmse",
        "rmse_lo",
        "rmse_hi",
        "bias",
        "coverage95",
        "coverage95_lo",
        "coverage95_hi",
        "mean_reported_sd",
        "predicted_over_rmse",
    ),
    text_columns=("quantity", "curve", "reason"),
    float_format=PLOTTED_FLOAT_FORMAT,
)
