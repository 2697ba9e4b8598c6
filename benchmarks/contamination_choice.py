"""How the series likelihood meets contaminated logs: with its mixture and without, scored on
the same bench replicates of clean and contaminated study designs.

Each replicate of a design (config/config.yaml, study.designs) is simulated once per variant
(the same seed: the same logs) and analysed as the workflow analyses logs
(``study.estimators.run_estimators``), the likelihood with its two-component mixture per point
(``science.likelihood.contamination``, reported) and with its curves' terms alone (the
estimator before the mixture).  Scored per (design, variant, parameter, curve) by
``study.estimators.score_estimators``: bias, RMSE, coverage with its exact 95 % interval,
reported sd over spread; and per (design, parameter, curve) the MSE efficiency of the mixture
against the curves' terms alone (MSE without / MSE with).

Usage (from the repository root; one process):
    .venv/bin/python benchmarks/contamination_choice.py --replicates 40 \
        --designs small small_early_10pc_1.5deg --out results/benchmarks/contamination_choice.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from fakirplane.resources import safe_load

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from fakirplane.contracts import CONTAMINATION_CHOICE  # noqa: E402
from fakirplane.io.files import write_table  # noqa: E402
from fakirplane.parallel import announce, progress_bar  # noqa: E402
from fakirplane.study.designs import resolve_designs  # noqa: E402
from fakirplane.study.estimators import (  # noqa: E402
    REPORTED,
    REPORTED_SETTING,
    run_estimators,
    score_estimators,
)

VARIANTS = {"mixture": True, "gaussian": False}
# CPU seconds per replicate (both variants), for the announcement: 1.6 s for a replicate of
# "small", 1.4 s of "small_early_10pc_1.5deg" (one replicate each, on the shared machine).
SECONDS_PER_REPLICATE = 2.0


def records(calibration, design, replicates, seed) -> pd.DataFrame:
    """The reported likelihood's records of every replicate, once per variant."""
    frames = []
    with progress_bar(len(replicates), design["name"], "replicate") as bar:
        for replicate in replicates:
            for variant, mixture in VARIANTS.items():
                frame = run_estimators(calibration, design, replicate, seed, contamination=mixture)
                keep = (frame["estimator"] == REPORTED) & (
                    (frame["setting"] == REPORTED_SETTING) | (frame["error"] != "")
                )
                frame = frame[keep].copy()
                frame["estimator"] = variant
                frames.append(frame)
            bar.update()
    return pd.concat(frames, ignore_index=True)


def scores(frame: pd.DataFrame) -> pd.DataFrame:
    """Scores per variant, with the mixture's MSE efficiency against the curves' terms alone."""
    table = score_estimators(frame, reported="mixture").rename(columns={"estimator": "variant"})
    mse = table.assign(mse=table["rmse"] ** 2).set_index(
        ["design", "parameter", "curve", "variant"]
    )["mse"]
    keys = list(zip(table["design"], table["parameter"], table["curve"], strict=True))
    with np.errstate(divide="ignore", invalid="ignore"):  # tau of a design without scatter: 0/0
        table["mse_efficiency"] = [
            np.float64(mse.get((*k, "gaussian"), np.nan)) / mse.get((*k, "mixture"), np.nan)
            for k in keys
        ]
    table.loc[table["variant"] != "mixture", "mse_efficiency"] = float("nan")
    return table[list(CONTAMINATION_CHOICE.columns)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicates", type=int, default=40)
    parser.add_argument("--designs", nargs="+", required=True)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    config = safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    study = config["study"]
    designs = resolve_designs(study["designs"])
    calibration = safe_load((REPO / study["calibration"]).read_text(encoding="utf-8"))
    announce(args.replicates * len(args.designs), "replicate", SECONDS_PER_REPLICATE)
    frames = [
        records(calibration, designs[name], range(args.replicates), study["seed"])
        for name in args.designs
    ]
    table = scores(pd.concat(frames, ignore_index=True))
    write_table(args.out, table, CONTAMINATION_CHOICE)
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
