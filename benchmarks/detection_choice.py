"""The trace detectors against a generic change-point segmentation, on the same bench traces.

The project's detector (science/detection/detector.py: a running median, the outflow rate's peaks
with scipy.signal.find_peaks, plateau steps, hinge onsets) against ruptures' kernel change-point
detection with the linear kernel (the L2 cost of a piecewise-constant mean; PELT search) on the
despiked reading, its segments' level steps above 0.05 g taken as avalanches and steps less than
1.5 s apart (one ramp cut in pieces) merged. Printed per dataset and method: the cost per run,
missed and false events, the onset-angle error and the mass error, against the traces' truth.

ruptures is not a dependency of the project; install it beside it to run this:
    .venv/bin/pip install ruptures
Usage (from the repository root):
    .venv/bin/python benchmarks/detection_choice.py [--penalty 20 200 2000] [--family SEED]

``--family SEED``: the traces of a member of the bench's family with every feature on (the
motor on its balance watch; bench.trace_features), drawn per dataset with that seed, and the
episode detector (science/detection/episodes.py, with the lag the lab would declare) beside;
the segmentation's steps are then merged within ``--merge-s`` (a smooth front lasts seconds).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from fakirplane import bench
from fakirplane.bench import trace_features
from fakirplane.bench.traces import resolve_trace_options, simulate_traces
from fakirplane.science.detection.detector import _running_median, detect_run, noise_sd
from fakirplane.science.detection.episodes import EpisodeSettings, detect_run_episodes
from fakirplane.study.detection import detection_scores, matched_table

REPO = Path(__file__).resolve().parents[1]
DATASETS = ("dg0.75_bottom", "dg0.2_D2_S14.14")
MERGE_S = 1.5
MIN_STEP_G = 0.05


def segmentation_events(t, angle, mass, penalty: float, merge_s: float = MERGE_S) -> pd.DataFrame:
    """Avalanches as the up-steps of a piecewise-constant segmentation of the reading."""
    import ruptures

    despiked = _running_median(mass, 5)
    sigma = noise_sd(mass)
    algo = ruptures.KernelCPD(kernel="linear", min_size=3).fit(despiked)
    breaks = [0, *algo.predict(pen=penalty * sigma**2 * np.log(len(despiked)))]
    levels = [despiked[a:b].mean() for a, b in zip(breaks[:-1], breaks[1:], strict=True)]
    events: list[list[float]] = []
    for i in range(1, len(levels)):
        step = levels[i] - levels[i - 1]
        if step <= MIN_STEP_G:
            continue
        at = t[breaks[i]]
        if events and at - events[-1][0] < merge_s:
            events[-1][2] += step
        else:
            events.append([at, float(np.interp(at, t, angle)), step])
    frame = pd.DataFrame(events, columns=["onset_time_s", "onset_angle_deg", "mass_g"])
    return frame.assign(mass_sd_g=np.nan, flags="")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--penalty", type=float, nargs="+", default=[20.0, 200.0, 2000.0])
    parser.add_argument("--family", type=int, default=None)
    parser.add_argument("--merge-s", type=float, default=None)
    args = parser.parse_args()
    merge_s = args.merge_s or (MERGE_S if args.family is None else 5.0)
    try:
        import ruptures  # noqa: F401
    except ImportError:
        raise SystemExit("ruptures is not installed: .venv/bin/pip install ruptures") from None
    configs = {d: (p, s) for d, p, s in bench.load_config(REPO / "config/bench/paper.yaml")}
    methods = [("detector", None)]
    methods += [("episodes", "episodes")] if args.family is not None else []
    methods += [(f"segmentation pen={p:g}", p) for p in args.penalty]
    every = {f: True for f in trace_features.FAMILY_FEATURES if f != "tilts_on"}
    print(
        f"{'dataset':18} {'method':24} {'ms/run':>7} {'missed':>6} {'false':>6} "
        f"{'bias deg':>9} {'sd deg':>7} {'mass rmse g':>11}"
    )
    for did in DATASETS:
        params, seed = configs[did]
        _, events, truth = bench.simulate_dataset(params, seed)
        options = None
        if args.family is not None:
            rng = np.random.default_rng([args.family, seed])
            options = resolve_trace_options(trace_features.feature_options(every, rng))
        _, traces, trace_truth = simulate_traces(truth, events, options, seed)
        lag_s = trace_features.declared_lag_s(options) if options else 0.0
        for name, penalty in methods:
            found, started = [], time.perf_counter()
            for run, trace in traces.items():
                t, a, m = (trace[c].to_numpy(float) for c in ("time_s", "angle_deg", "mass_g"))
                if penalty is None:
                    frame = detect_run(t, a, m).events
                elif penalty == "episodes":
                    settings = EpisodeSettings(lag_s=lag_s)
                    frame = detect_run_episodes(t, a, m, settings, resolution_g=0.01).events
                else:
                    frame = segmentation_events(t, a, m, penalty, merge_s)
                found.append(frame.assign(run=run))
            ms = 1000 * (time.perf_counter() - started) / len(traces)
            s = detection_scores(matched_table(pd.concat(found, ignore_index=True), trace_truth))
            print(
                f"{did:18} {name:24} {ms:7.1f} {s['missed']:6d} {s['false']:6d} "
                f"{s['angle_bias_deg']:9.4f} {s['angle_sd_deg']:7.4f} {s['mass_rmse_g']:11.3f}"
            )


if __name__ == "__main__":
    main()
