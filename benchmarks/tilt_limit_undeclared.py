"""The tilt_limit design with its limit declared, left out of dataset.yaml (read from the runs),
and left out with the reading from the runs switched off (the behaviour before it): the same
truths and runs, scored by the study's own scoring (``study.estimators``).

One process, replicates in order; prints the reported likelihood's rows for theta1, theta2,
lambda, theta1(Delta) and the slope, and how each dataset's limit was found.

Usage (from the repository root):
    .venv/bin/python benchmarks/tilt_limit_undeclared.py [--replicates 100] [--out records.csv]
"""

from __future__ import annotations

import argparse
import collections
import math
from pathlib import Path

import pandas as pd

from fakirplane.parallel import progress_bar
from fakirplane.resources import safe_load
from fakirplane.science.likelihood import censoring
from fakirplane.study.designs import resolve_designs
from fakirplane.study.estimators import REPORTED_SETTING, run_estimators, score_estimators
from fakirplane.study.replicates import replicate_truth, simulate_replicate

REPO = Path(__file__).resolve().parents[1]
PARAMETERS = ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_fakir_deg", "collapse_slope")


def _no_inference(events, angle_resolution_deg):
    return censoring.TiltLimit(math.nan, censoring.NONE)


ARMS = (
    ("declared", "tilt_limit", censoring.infer_tilt_limit),
    ("undeclared_inferred", "tilt_limit_undeclared", censoring.infer_tilt_limit),
    ("undeclared_not_inferred", "tilt_limit_undeclared", _no_inference),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicates", type=int, default=100)
    parser.add_argument("--out", type=Path, default=None, help="write the records here")
    args = parser.parse_args()
    config = safe_load((REPO / "config/config.yaml").read_text())
    calibration = safe_load((REPO / config["study"]["calibration"]).read_text())
    designs = resolve_designs(config["study"]["designs"])
    seed, method = config["study"]["seed"], config["study"]["estimators"]["method"]
    frames = []
    bar = progress_bar(args.replicates, "tilt_limit_undeclared", "replicate")
    sources = collections.Counter()
    real = censoring.infer_tilt_limit
    for r in range(args.replicates):
        for label, name, infer in ARMS:
            censoring.infer_tilt_limit = infer  # tilt_limit() looks it up in the module
            try:
                frame = run_estimators(calibration, designs[name], r, seed, method=method)
            finally:
                censoring.infer_tilt_limit = real
            frames.append(frame.assign(design=label))
        truth = replicate_truth(calibration, r, seed, design=designs["tilt_limit_undeclared"])
        for ds in simulate_replicate(truth)[0].values():
            found = censoring.tilt_limit(ds)
            sources[(found.source, found.tilt_limit_deg)] += 1
        bar.update()
    bar.close()
    records = pd.concat(frames, ignore_index=True)
    if args.out:
        records.to_csv(args.out, index=False)
    table = score_estimators(records)
    table = table[
        (table["estimator"] == "likelihood")
        & (table["setting"] == REPORTED_SETTING)
        & table["parameter"].isin(PARAMETERS)
    ]
    columns = ["design", "parameter", "curve", "n_estimates", "bias", "bias_se", "coverage95"]
    columns += ["coverage95_lo", "coverage95_hi", "sd_over_spread"]
    print(table[columns].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print("tilt limits of the undeclared design's datasets:", dict(sources))


if __name__ == "__main__":
    main()
