"""How the collapse slope's 95 % interval covers when the collapse has one or two fakir planes.

With fewer than three planes the collapse cannot estimate the planes' scatter about its line
(tau) and takes it as 0 (domain.MIN_PLANES_FOR_SCATTER), so its interval is right only if the
planes lie on the line. This measures it on virtual-bench replicates of a cheap one-grain design
(d_g = 0.6 mm, the plane without nails and one or two fakir planes, 7 runs each), analysed as the
workflow does (study.estimators.run_estimators: the likelihood of the series, then the reported
collapse), with the planes on the line (tau = 0) and off it by the bundled logs' scatter (tau =
0.013 in tan theta1, each curve on its own). One process, seeded: the table is byte-stable.

    python benchmarks/few_planes_coverage.py [N]      # N replicates per design (default 100)

writes results/benchmarks/few_planes_coverage.csv: per design, the replicates, the share whose
interval holds the true slope, and its exact (Clopper-Pearson) 95 % interval.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from fakirplane.io.files import write_text
from fakirplane.parallel import announce, progress_bar
from fakirplane.resources import safe_load
from fakirplane.science.stats import coverage_interval
from fakirplane.study.designs import resolve_design
from fakirplane.study.estimators import REPORTED, REPORTED_SETTING, run_estimators
from fakirplane.words import plural

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results/benchmarks/few_planes_coverage.csv"
SEED = 20261223
PLANES = {
    1: [{"nail_diameter_mm": 2.0, "nail_spacing_mm": 10.0}],
    2: [
        {"nail_diameter_mm": 2.0, "nail_spacing_mm": 10.0},
        {"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0},
    ],
}
TAUS = (0.0, 0.013)
# CPU seconds per replicate of one design, for the announcement: 0.16-0.20 s for each of the
# four designs after the first replicate (0.46 s), on the shared machine.
SECONDS_PER_REPLICATE = 0.2


def designs() -> dict[str, dict]:
    out = {}
    for n_planes, planes in PLANES.items():
        for tau in TAUS:
            name = f"planes{n_planes}_tau{tau:g}"
            out[name] = resolve_design(
                name,
                {
                    "description": "d_g = 0.6 mm, no nails and "
                    f"{plural(n_planes, 'fakir plane', in_words=False)}, "
                    f"7 runs, tau {tau:g}",
                    "grains": [0.6],
                    "planes": planes,
                    "runs": 7,
                    "slope": [5.5, 5.5],
                    "tau": tau,
                },
            )
    return out


def main(n_replicates: int) -> None:
    calibration = safe_load((ROOT / "config/bench/paper.yaml").read_text(encoding="utf-8"))
    rows = []
    all_designs = designs()
    total = n_replicates * len(all_designs)
    announce(total, "replicate", SECONDS_PER_REPLICATE)
    bar = progress_bar(total, "few planes coverage", "replicate")
    for name, design in all_designs.items():
        covered = n = failed = 0
        for replicate in range(n_replicates):
            records = run_estimators(calibration, design, replicate, SEED)
            bar.update()
            ok = records[
                (records["estimator"] == REPORTED)
                & (records["parameter"] == "collapse_slope")
                & (records["setting"] == REPORTED_SETTING)
                & (records["error"] == "")
            ]
            if ok.empty:
                failed += 1
                continue
            row = ok.iloc[0]
            n += 1
            covered += int(row["lo"] <= row["truth"] <= row["hi"])
        lo, hi = coverage_interval(covered, n)
        rows.append(
            {
                "design": name,
                "n_fakir_planes": len(design["planes"]),
                "tau": design["tau"],
                "n_replicates": n_replicates,
                "n_failed": failed,
                "n_covered": covered,
                "coverage95": covered / n if n else float("nan"),
                "coverage95_lo": lo,
                "coverage95_hi": hi,
            }
        )
    bar.close()
    table = pd.DataFrame(rows)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    write_text(OUT, table.to_csv(index=False, float_format="%.4g", lineterminator="\n"))
    print(table.to_string(index=False))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
