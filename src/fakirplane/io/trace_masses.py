"""The balance readings of one trace against its row of runs.csv: no reading beyond the
balance's range; grams, not kilograms; a balance that moved; not a balance stuck at the top of
its range (a part of ``io.traces``'s checks)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import Problem
from ..words import plural

# A reading stuck at its largest value for this long at the end, while runs.csv says more
# flowed, is a balance over its range.
FLAT_TOP_S = 2.0
FLAT_TOP_SHORTFALL = 0.02  # of the pour
# A reading beyond this many times the pour (and above SPIKE_MIN_G) cannot be a weighing.
SPIKE_POUR_FACTOR = 2.0
SPIKE_MIN_G = 10.0
# A balance rising this many times less than runs.csv says reads kilograms (a thousand, within
# a few for the residual's and the noise's share).
KG_RATIO = (300.0, 3000.0)
# A balance whose readings all lie within this of each other never moved.
FLAT_BALANCE_G = 1e-9


def _rows_text(lines: np.ndarray) -> str:
    from .traces import _rows_text as rows_text

    return rows_text(lines)


def _sampling_step(t: np.ndarray) -> float:
    from .traces import _sampling_step as step

    return step(t)


def check_range(mass, lines, run: pd.Series, path: str, range_g: float | None) -> list:
    """No reading beyond the balance's range, nor far above all that was poured (a glitch, or a
    spike beyond the range: the pan cannot hold more than the pour, impacts aside)."""
    limit = float(range_g) if range_g else SPIKE_POUR_FACTOR * float(run["pour_mass_g"])
    limit = max(limit, SPIKE_MIN_G) if not range_g else limit
    beyond = np.nonzero(np.abs(mass) > limit)[0]
    if not len(beyond):
        return []
    what = (
        f"the balance's range of {range_g:g} g (balance_range_g)"
        if range_g
        else f"{SPIKE_POUR_FACTOR:g} x the pour of {float(run['pour_mass_g']):g} g (runs.csv)"
    )
    worst = float(mass[beyond][np.argmax(np.abs(mass[beyond]))])
    return [
        Problem(
            path,
            f"{plural(len(beyond), 'reading', in_words=False)} beyond {what}, "
            f"the largest {worst:.6g} g "
            f"({_rows_text(lines[beyond])}): a spike or glitch the balance cannot have weighed",
            "delete those rows (a missing reading is better than a wrong one), or check the "
            "balance's range in dataset.yaml",
            column="mass_g",
        )
    ]


def check_masses(
    t: np.ndarray,
    mass: np.ndarray,
    lines: np.ndarray,
    run: pd.Series,
    path: str,
    short: bool = False,
) -> list[Problem]:
    """Grams, not kilograms; a balance that rises at all; not a balance stuck at the top of its
    range.  ``short``: the trace stops before the run did (said on its own; a rise cut short
    by it is no further problem)."""
    expected = float(run["pour_mass_g"] - run["residual_mass_g"])
    rise = float(
        np.median(mass[-max(1, len(mass) // 50) :]) - mass[: max(1, len(mass) // 50)].mean()
    )
    if expected > 1.0 and rise < 0.02 * expected and not short:
        return [_small_rise(mass, rise, expected, path)]
    if short:
        return []  # a trace that stops early is told so (_check_reach), not read as a top
    step = _sampling_step(t)
    top = float(mass.max())
    flat = len(mass) - int(np.argmax(mass == top))
    if (
        step > 0
        and flat * step >= FLAT_TOP_S
        and np.all(mass[-flat:] == top)
        and expected - top > FLAT_TOP_SHORTFALL * float(run["pour_mass_g"])
    ):
        return [
            Problem(
                path,
                f"the balance stays at {top:.6g} g for the last {flat * step:.3g} s while "
                f"runs.csv says {expected:.6g} g flowed off: the balance was over its range",
                "weigh with a balance of larger range (or empty the pan during the run)",
                column="mass_g",
                line=int(lines[-flat]),
            )
        ]
    return []


def _small_rise(mass: np.ndarray, rise: float, expected: float, path: str) -> Problem:
    """What a balance that rises far less than runs.csv says flowed off tells: readings in
    kilograms (about a thousand times too small), a balance that never moved, or else only that
    the two disagree."""
    said = f"while runs.csv says {expected:.4g} g flowed off"
    if KG_RATIO[0] <= expected / max(rise, 1e-300) <= KG_RATIO[1] and rise > 0:
        return Problem(
            path,
            f"the balance rises by {rise:.4g} only, {said}: about a thousand times too "
            "little, the masses look like kilograms",
            "write the balance readings in grams (x 1000)",
            column="mass_g",
        )
    if float(mass.max() - mass.min()) <= FLAT_BALANCE_G:
        return Problem(
            path,
            f"the balance reading never changes (always {float(mass[0]):.6g} g), {said}: the "
            "balance was not recording",
            "check the balance's connection and that the file is its log of this run",
            column="mass_g",
        )
    return Problem(
        path,
        f"the balance rises by {rise:.4g} g only, {said}",
        "check that the file is this run's whole trace and that the balance sat under the "
        "plane's edge, tared; or correct the masses in runs.csv",
        column="mass_g",
    )
