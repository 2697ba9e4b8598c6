"""Where the episode detector's mass errors come from, on the bench's family of traces.

Per matched avalanche, the error (true mass - detected mass) is split into
- **tail after**: its own stragglers that reach the balance after the level after it was read
  (the end of the plateau window), which the detector does not count;
- **neighbour**: stragglers of other avalanches that reach the balance between its onset and
  that read (counted to it by the detector, to their own avalanche by the truth);
- **rest**: the plateaus' noise and drift, what the two lines miss otherwise.
Each is compared with the reported sd; the coverage is given with each part taken out.  The
straggler arrivals are recorded from the bench while it simulates (an instrument of this study
only: the detector never sees them).

Usage (from the repository root):
    .venv/bin/python benchmarks/mass_error_sources.py [--seeds 1 2 3] [--datasets ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fakirplane.bench import traces as bench_traces
from fakirplane.parallel import announce, progress_bar, row_done
from fakirplane.science.detection import episodes
from fakirplane.science.stats import Z95
from fakirplane.study.detection import bench_runs, traces_condition

REPO = Path(__file__).resolve().parents[1]
# CPU seconds per (condition, seed) and dataset, for the announcement: 1.5-1.8 s per condition
# on the two default datasets after the first (4.6 s), on the shared machine.
SECONDS_PER_JOB_DATASET = 0.9
# (name, family features, trace options): the tail and the tilting motor, one switch at a time
CONDITIONS = (
    ("no tail, holds", ["front"], {"straggler_fraction": 0.0}),
    ("tail 1 %, 2 s, holds", ["front"], {"straggler_fraction": 0.01, "straggler_time_s": 2.0}),
    ("tail 3 %, 2 s, holds", ["front"], {"straggler_fraction": 0.03, "straggler_time_s": 2.0}),
    ("tail 1 %, 4 s, holds", ["front"], {"straggler_fraction": 0.01, "straggler_time_s": 4.0}),
    ("tail 3 %, 4 s, holds", ["front"], {"straggler_fraction": 0.03, "straggler_time_s": 4.0}),
    ("no tail, tilts on", ["front", "tilts_on"], {"straggler_fraction": 0.0}),
    ("tail 1 %, 2 s, tilts on", ["front", "tilts_on"], {"straggler_time_s": 2.0}),
    (
        "tail 3 %, 4 s, tilts on",
        ["front", "tilts_on"],
        {"straggler_fraction": 0.03, "straggler_time_s": 4.0},
    ),
    ("family tail", ["front", "tail"], {}),
    ("family tail, tilts on", ["front", "tail", "tilts_on"], {}),
)


class Recorder:
    """The bench's straggler arrivals and the detector's plateau reads, in call order."""

    def __init__(self):
        self.grains: list[tuple] = []  # per run: (true onsets, arrival times, grain g)
        self.added: list[tuple] = []  # per run: (time, the stragglers' mass in so far)
        self.reads: list[tuple] = []  # per run: (onsets, read times, drift terms), final pass
        self._stragglers = bench_traces._stragglers
        self._masses = episodes._masses
        self._detect = episodes.detect_run_episodes
        self._last = None

    def install(self):
        rec = self

        def stragglers(time, onsets, masses, collected, main, o, rng):
            before = collected.copy()
            out = rec._stragglers(time, onsets, masses, collected, main, o, rng)
            arrive, grain = _arrivals(time, collected - before, onsets, masses, o)
            rec.grains.append((np.asarray(onsets, float), arrive, grain))
            rec.added.append((np.asarray(time, float), collected - before))
            return out

        def masses(t, m, rate, events, onsets, baselines, sigma, level_sd, s, per_s):
            # the runs are simulated first, then detected in the same order
            added = rec.added[len(rec.reads)]
            term = _straggler_drift(t, added, events, onsets, baselines, s, per_s)
            rec._last = (list(onsets), _read_times(t, events, s, per_s), term)
            return rec._masses(t, m, rate, events, onsets, baselines, sigma, level_sd, s, per_s)

        def detect(*args, **kwargs):
            out = rec._detect(*args, **kwargs)
            rec.reads.append(rec._last)
            return out

        bench_traces._stragglers = stragglers
        episodes._masses = masses
        episodes.detect_run_episodes = detect

    def take(self):
        grains, reads = self.grains, self.reads
        self.grains, self.reads, self.added = [], [], []
        return grains, reads


def _arrivals(time, added, onsets, masses, o):
    """The arrival times of the grains added (the steps of the added mass) and their mass."""
    steps = np.diff(np.concatenate([[0.0], added]))
    at = np.nonzero(steps > 0)[0]
    return time[at], steps[at]


def _straggler_drift(t, added, events, onsets, baselines, s, per_s):
    """Per event, the drift a local slope rule would take off (the median slope of the settled
    baselines around it times the span read over, as the detector did before it stopped taking
    any off) and the part of it that is the stragglers' creep in those baselines (the same rule
    on the baselines with the stragglers' own mass taken out): [(taken off g, stragglers g)]."""
    added = np.interp(t, *added)
    n = len(t)
    settle = round(s.settling_s * per_s)
    level_n = max(3, round(s.level_window_s * per_s))
    slopes, clean = [], []
    for k, ((lo, _), (line, ok)) in enumerate(zip(events, baselines, strict=True)):
        begin = 0 if k == 0 else min(n, events[k - 1][1] + settle)
        a = max(begin, lo - level_n)
        if not ok or lo - a < 3:
            slopes.append(np.nan)
            clean.append(np.nan)
            continue
        slopes.append(line[1])
        clean.append(line[1] - float(np.polyfit(t[a:lo], added[a:lo], 1)[0]))
    slopes, clean = np.array([*slopes, np.nan]), np.array([*clean, np.nan])
    reads = _read_times(t, events, s, per_s)
    out = []
    for k in range(len(events)):
        near, near_clean = slopes[max(0, k - 1) : k + 2], clean[max(0, k - 1) : k + 2]
        ok = np.isfinite(near)
        if not ok.any() or not np.isfinite(reads[k]):
            out.append((0.0, 0.0))
            continue
        span = reads[k] - onsets[k]
        taken = float(np.median(near[ok])) * span
        out.append((taken, taken - float(np.median(near_clean[ok])) * span))
    return out


def _read_times(t, events, s, per_s):
    """When the detector reads the level after each event (as episodes._masses does)."""
    settle = round(s.settling_s * per_s)
    level_n = max(3, round(s.level_window_s * per_s))
    windows = episodes.read_windows(len(t), events, settle, level_n)
    return [float(t[b - 1]) if b - a >= 5 else np.nan for a, b in windows]


def decompose(matched, grains, reads):
    """Per matched event: (error g, tail after g, neighbour g, drift a local slope rule takes
    off g, its stragglers' part g, sd g)."""
    rows = []
    runs = sorted(matched["run"].unique())
    for i, run in enumerate(runs):
        own = matched[(matched["run"] == run) & (matched["status"] == "matched")]
        true_onsets, arrive, grain = grains[i]
        onsets, read_t, drift_term = reads[i]
        lag = float(own["lag_s"].iloc[0]) if len(own) else 0.0
        owner = np.searchsorted(true_onsets, arrive, side="right") - 1
        for row in own.itertuples():
            k = int(np.argmin(np.abs(np.asarray(onsets) - lag - row.time_s)))
            j = int(np.argmin(np.abs(true_onsets - row.true_time_s)))
            end = read_t[k]
            if not np.isfinite(end):
                continue
            start = onsets[k]
            mine = owner == j
            tail_after = float(grain[mine & (arrive > end)].sum())
            inside = (arrive > start) & (arrive <= end)
            neighbour = -float(grain[~mine & inside].sum())
            taken, stragglers = drift_term[k]
            error = row.true_mass_g - row.mass_g
            rows.append((error, tail_after, neighbour, taken, stragglers, row.mass_sd_g))
    return np.array(rows).reshape(-1, 6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", nargs="+", default=["dg0.75_bottom", "dg0.2_D2_S14.14"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    args = parser.parse_args()
    rec = Recorder()
    rec.install()
    runs = bench_runs(REPO / "config/bench/paper.yaml", only=set(args.datasets))
    print(
        f"{'condition':26} {'seed':>4} {'n':>4} {'cov95':>6} {'-tail':>6} {'-t-nbr':>6} "
        f"{'slope':>6} {'-strag':>6} {'err':>7} {'taken':>7} {'strag':>7} {'tail':>6} "
        f"{'nbr':>6} {'rest':>6} {'sd':>6}"
    )
    jobs = [(c, seed) for c in CONDITIONS for seed in args.seeds]
    announce(len(jobs), "condition-seed pair", SECONDS_PER_JOB_DATASET * len(runs))
    bar = progress_bar(len(jobs), "mass error sources", "condition")
    for (name, features, options), seed in jobs:
        rows = []
        for one in runs:  # one dataset at a time: the records are in its runs' order
            rec.take()
            _, matched, _, _ = traces_condition(
                [one],
                options,
                {"method": "episodes"},
                family={"features": features, "seed": seed},
            )
            rows.append(decompose(matched, *rec.take()))
        e, tail, nbr, taken, strag, sd = np.concatenate(rows).T
        rest = e - tail - nbr

        def cov(x, sd=sd):
            return float(np.mean(np.abs(x) <= Z95 * sd))

        def rms(x):
            return float(np.sqrt(np.mean(x**2)))

        # with the slope rule, the error grows by what it takes off; without the
        # stragglers' part of it, by the rest
        old, old_clean = e + taken, e + taken - strag
        row_done(
            bar,
            f"{name:26} {seed:4d} {len(e):4d} {cov(e):6.3f} {cov(e - tail):6.3f} "
            f"{cov(rest):6.3f} {cov(old):6.3f} {cov(old_clean):6.3f} {np.mean(e):+7.3f} "
            f"{np.mean(taken):+7.3f} {np.mean(strag):+7.3f} {rms(tail):6.3f} "
            f"{rms(nbr):6.3f} {rms(rest):6.3f} {rms(sd):6.3f}",
        )
    bar.close()


if __name__ == "__main__":
    main()
