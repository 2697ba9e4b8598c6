"""The study tables the documents quote, made from the committed tables of results/benchmarks/.

A document holds each such table between two markers, which a Markdown reader does not show:

    <!-- generated: speed_accuracy_coverage -->
    | ... the table ... |
    <!-- end generated: speed_accuracy_coverage -->

The table between them is this module's, from the CSV as it is: after a study is run again,
``python -m fakirplane.report.doc_tables`` writes every block of every document anew (and names
the blocks it changed), and ``--check`` names the blocks that differ from their CSV
(tests/test_doc_tables.py holds the documents to it).  Numbers are formatted here and nowhere else.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from ..contracts import (
    COLLAPSE_ESTIMATORS,
    CONTAMINATION_CHOICE,
    DETECTION_TRADE,
    SPEED_ACCURACY,
)
from ..io.files import read_table, write_text
from ..words import noun_for

BENCHMARKS = "results/benchmarks"
DOCUMENTS = ("README.md", "docs/uncertainty.md", "docs/detection.md")
_BLOCK = re.compile(
    r"(?P<head><!-- generated: (?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)"
    r"(?P<tail><!-- end generated: (?P=name) -->)",
    re.S,
)


# ---------------------------------------------------------------------------------- formats


def _fixed(value: float, digits: int) -> str:
    return "" if not math.isfinite(value) else f"{value:.{digits}f}"


def _signed(value: float, digits: int) -> str:
    return f"{value:+.{digits}f}".replace("-", "−")


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    def line(cells):
        return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|"

    return "\n".join(line(r) for r in [header, ["---"] * len(header), *rows]) + "\n"


# --------------------------------------------------------------------------- speed/accuracy

# The methods' names in the documents, each with its setting.
_METHOD_NAMES = {
    "covariance": lambda s: "covariance",
    "profile": lambda s: "profile likelihood",
    "bootstrap": lambda s: f"bootstrap of whole runs, {s.split('=')[1]}",
    "emcee": lambda s: f"MCMC (emcee), {s.split('=')[1]} steps",
}
_SPEED_PARAMETERS = (("theta1_deg", 3), ("theta2_deg", 3), ("lambda_mm", 3), ("collapse_slope", 2))


def speed_accuracy_coverage(table: pd.DataFrame) -> str:
    """Per method and setting: its seconds per dataset, the 95 % coverage of each parameter and
    the replicates (results/benchmarks/speed_accuracy.csv)."""
    rows = []
    for (method, setting), g in table.groupby(["method", "setting"], sort=False):
        by = g.set_index("parameter")
        name = _METHOD_NAMES[method](setting)
        name = f"**{name}** (default)" if bool(g["default"].iloc[0]) else name
        rows.append(
            [name, f"{float(g['seconds_per_dataset'].iloc[0]):#.2g}"]
            + [_fixed(float(by.loc[p, "coverage95"]), d) for p, d in _SPEED_PARAMETERS]
            + [str(int(g["n_replicates"].max()))]
        )
    header = ["method (setting)", "s per dataset", "θ1", "θ2", "λ", "collapse slope"]
    return _markdown(header + ["replicates"], rows)


def speed_accuracy_default(table: pd.DataFrame) -> str:
    """The default method's RMSE of each parameter, with the biases worth a word."""
    by = table[table["default"].astype(bool)].set_index("parameter")

    def rmse(parameter, digits, unit=""):
        return f"{float(by.loc[parameter, 'rmse']):.{digits}f}{unit}"

    def bias(parameter, digits, unit=""):
        return f"bias {_signed(float(by.loc[parameter, 'bias']), digits)}{unit}"

    return (
        "RMSE of the default method (the point estimates of covariance and profile are the same"
        f" fit): θ1 {rmse('theta1_deg', 2, '°')}, θ2 {rmse('theta2_deg', 2, '°')}"
        f" ({bias('theta2_deg', 2, '°')}), λ {rmse('lambda_mm', 3, ' mm')}, collapse slope"
        f" {rmse('collapse_slope', 3)} ({bias('collapse_slope', 3)}).\n"
    )


# --------------------------------------------------------------------------------- estimators

# The collapse variants beside the reported one, as the documents name them.
_VARIANTS = (
    ("likelihood", "independent/wald"),
    ("likelihood", "correlated/wald"),
    ("likelihood", "correlated/profile"),
    ("two_stage", "none"),
)


def _coverage(row: pd.Series) -> str:
    """A coverage to 3 decimals, in bold where its exact 95 % interval lies below 0.95."""
    text = _fixed(float(row["coverage95"]), 3)
    return f"**{text}**" if float(row["coverage95_hi"]) < 0.95 else text


def collapse_slope_coverage(table: pd.DataFrame) -> str:
    """Per design, the collapse slope: the reported estimator's coverage with its exact
    interval and sd over spread, each variant's coverage, and the efficiencies where the planes
    lie on the line (results/benchmarks/collapse_estimators.csv)."""
    slope = table[(table["parameter"] == "collapse_slope")]
    rows = []
    for design, g in slope.groupby("design", sort=False):
        reported = g[g["reported"].astype(bool)].iloc[0]
        by = g.set_index(["estimator", "setting"])
        variants = [_coverage(by.loc[key]) for key in _VARIANTS]
        paper = float(by.loc[("two_stage", "none"), "efficiency_crlb_mse"])
        ours = float(reported["efficiency_crlb_mse"])
        efficiency = "" if not math.isfinite(ours) else f"{ours:.2f} / {_fixed(paper, 2)}"
        interval = (
            f"[{float(reported['coverage95_lo']):.2f}, {float(reported['coverage95_hi']):.2f}]"
        )
        rows.append(
            [design, f"{_coverage(reported)} {interval}", _fixed(reported["sd_over_spread"], 2)]
            + variants
            + [efficiency]
        )
    header = [
        "design",
        "**reported** (correlated offsets, HKSJ)",
        "sd / spread",
        "independent, normal",
        "correlated, normal",
        "correlated, profile",
        "paper's two-stage",
        "efficiency, reported / paper's",
    ]
    return _markdown(header, rows)


# The designs whose per-plane coverage the documents show (every design is in the CSV).
PER_PLANE_DESIGNS = ("bundled", "small", "small_4runs", "small_heavy_tails", "tilt_limit")
_PER_PLANE = [
    (parameter, curve)
    for parameter in ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_fakir_deg")
    for curve in ("start", "stop")
]


def per_plane_coverage(table: pd.DataFrame) -> str:
    """Per design of ``PER_PLANE_DESIGNS``: the coverage of each per-plane parameter by the
    likelihood (reported) and by the paper's fits, with theta2's biases (deg)."""
    table = table.assign(curve=table["curve"].fillna("").astype(str))
    rows = []
    for design in [d for d in PER_PLANE_DESIGNS if d in set(table["design"])]:
        g = table[table["design"] == design]
        ours = g[g["reported"].astype(bool)].set_index(["parameter", "curve"])
        paper = g[g["estimator"] == "two_stage"].set_index(["parameter", "curve"])
        cells = []
        for key in _PER_PLANE:
            cell = f"{float(ours.loc[key, 'coverage95']):.3f} / "
            cell += f"{float(paper.loc[key, 'coverage95']):.3f}"
            if key[0] == "theta2_deg":
                cell += (
                    f" ({_signed(float(ours.loc[key, 'bias']), 2)} / "
                    f"{_signed(float(paper.loc[key, 'bias']), 2)})"
                )
            cells.append(cell)
        rows.append([design, *cells])
    header = ["design", "θ1 start", "θ1 stop", "θ2 start (bias)", "θ2 stop (bias)"]
    header += ["λ start", "λ stop", "θ1(Δ) start", "θ1(Δ) stop"]
    return _markdown(header, rows)


def few_planes_coverage(table: pd.DataFrame) -> str:
    """Per design of one or two fakir planes: the planes' true scatter, the replicates whose
    interval held the slope, and the coverage with its exact interval
    (results/benchmarks/few_planes_coverage.csv)."""
    rows = []
    for _, r in table.iterrows():
        tau = "0 (on the line)" if float(r["tau"]) == 0 else f"{float(r['tau']):g}"
        rows.append(
            [
                str(int(r["n_fakir_planes"])),
                tau,
                f"{int(r['n_covered'])} / {int(r['n_replicates'])}",
                f"{float(r['coverage95']):.3f} [{float(r['coverage95_lo']):.3f}, "
                f"{float(r['coverage95_hi']):.3f}]",
            ]
        )
    header = ["fakir planes", "planes' true scatter τ", "covered"]
    return _markdown(header + ["coverage of the 95 % interval"], rows)


# ------------------------------------------------------------------------ contamination choice

_NAMES = {
    ("collapse_slope", ""): "collapse slope",
    **{
        (parameter, curve): f"{symbol} {curve}"
        for parameter, symbol in (
            ("theta1_deg", "θ1"),
            ("theta2_deg", "θ2"),
            ("lambda_mm", "λ"),
            ("theta1_fakir_deg", "θ1(Δ)"),
        )
        for curve in ("start", "stop")
    },
}
_SLOPE = ("collapse_slope", "")
# The rows the documents show of each contaminated design: what the contamination moves.
CONTAMINATION_ROWS = {
    "small_early_10pc_1.5deg": [
        _SLOPE,
        ("theta1_deg", "start"),
        ("theta2_deg", "start"),
        ("lambda_mm", "start"),
        ("theta1_fakir_deg", "start"),
        ("theta1_fakir_deg", "stop"),
    ],
    "small_early_5pc_0.75deg": [_SLOPE, ("theta1_deg", "start"), ("theta1_fakir_deg", "start")],
    **{
        design: [
            _SLOPE,
            ("theta1_deg", "stop"),
            ("theta2_deg", "stop"),
            ("lambda_mm", "stop"),
            ("theta1_fakir_deg", "stop"),
            ("theta1_deg", "start"),
        ]
        for design in ("small_outliers_drained", "small_outliers_cap")
    },
}


def _bias(r: pd.Series) -> str:
    """A bias with its standard error: 3 decimals below 1, else 3 significant digits."""

    def number(x: float, signed: bool) -> str:
        text = f"{x:+.3f}" if abs(x) < 1 else f"{x:+.3g}"
        return (text if signed else text.lstrip("+")).replace("-", "−")

    return f"{number(float(r['bias']), True)} ± {number(float(r['bias_se']), False)}"


def _efficiency(x: float) -> str:
    if x < 10:
        return f"{x:.2f}"
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def contamination_choice(table: pd.DataFrame) -> str:
    """Per contaminated design (``CONTAMINATION_ROWS``): coverage with its exact interval and
    bias ± se of the likelihood with its mixture and without, and the mixture's MSE efficiency
    (results/benchmarks/contamination_choice.csv)."""
    table = table.assign(curve=table["curve"].fillna("").astype(str))
    rows = []
    for design, keys in CONTAMINATION_ROWS.items():
        g = table[table["design"] == design]
        if g.empty:
            continue
        by = {v: t.set_index(["parameter", "curve"]) for v, t in g.groupby("variant")}
        for i, key in enumerate(keys):
            mixture, without = by["mixture"].loc[key], by["gaussian"].loc[key]
            cells = [
                f"{float(r['coverage95']):.3f} [{float(r['coverage95_lo']):.2f}, "
                f"{float(r['coverage95_hi']):.2f}]"
                for r in (mixture, without)
            ]
            label = f"`{design}` ({int(g['n_replicates'].max())})" if i == 0 else ""
            rows.append(
                [label, _NAMES[key], *cells, _bias(mixture), _bias(without)]
                + [_efficiency(float(mixture["mse_efficiency"]))]
            )
    header = ["design (N)", "parameter", "coverage, mixture", "coverage, without"]
    header += ["bias, mixture", "bias, without", "MSE efficiency"]
    return _markdown(header, rows)


# ---------------------------------------------------------------------------------- detection


def _detection_cells(r: pd.Series) -> dict[str, str]:
    own = (
        f"{r['theta1_shift_own_max']:.2f} / {r['theta2_shift_own_max']:.2f} / "
        f"{r['lambda_shift_own_max']:.2f} ({r['slope_shift_own']:.3f})"
    )
    return {
        "errors": f"{int(r['missed'])} / {int(r['false'])} "
        f"({100 * r['missed_false_fraction']:.2f} %)",
        "onset": f"{r['angle_bias_deg']:+.4f} ± {r['angle_sd_deg']:.4f}",
        "masses": f"{100 * r['mass_coverage95']:.1f} %",
        "ms": f"{1000 * r['detect_seconds_per_run']:.1f}",
        "shifts": f"{r['theta1_shift_max']:.2f} / {r['theta2_shift_max']:.2f} / "
        f"{r['lambda_shift_max']:.2f}",
        "slope": f"{r['slope_shift']:.3f}",
        "own": own,
    }


def _true_events(table: pd.DataFrame) -> str:
    counts = sorted({int(n) for n in table["true_events"]})
    return " or ".join(map(str, counts))


_FAMILY = "family_"
_RATES = "method=rates"


def detection_trade_rates(table: pd.DataFrame) -> str:
    """The conditions measured with the rates detector on the bench's own trace model (every
    condition not of the family), what each changes, its detection and its fits' shifts."""
    rows = []
    plain = table[~table["condition"].str.startswith(_FAMILY)]
    for _, r in plain.iterrows():
        changed = [c for c in str(r["changed"]).split("; ") if c and c != _RATES]
        c = _detection_cells(r)
        rows.append(
            [r["condition"], "; ".join(changed) or "defaults", c["errors"], c["onset"]]
            + [c["masses"], c["ms"], c["shifts"], c["slope"], c["own"]]
        )
    header = [
        "condition",
        "changed",
        f"missed / false (of {_true_events(plain)})",
        "onset bias ± sd (deg)",
        "masses in 95 %",
        "ms/run",
        "θ1 / θ2 / λ largest shift",
        "slope shift",
        "the detector's own: θ1 / θ2 / λ (slope)",
    ]
    return _markdown(header, rows)


def detection_trade_family(table: pd.DataFrame) -> str:
    """The family's conditions (name without its ``family_`` prefix, in order of name)."""
    family = table[table["condition"].str.startswith(_FAMILY)].copy()
    family["name"] = family["condition"].str.removeprefix(_FAMILY)
    rows = []
    for _, r in family.sort_values("name", kind="stable").iterrows():
        c = _detection_cells(r)
        rows.append([r["name"], c["errors"], c["onset"], c["masses"]])
        rows[-1] += [c["shifts"], c["slope"], c["own"]]
    header = [
        "condition",
        f"missed / false (of {_true_events(family)})",
        "onset bias ± sd (deg)",
        "masses in 95 %",
        "θ1 / θ2 / λ largest shift",
        "slope shift",
        "the detector's own: θ1 / θ2 / λ (slope)",
    ]
    return _markdown(header, rows)


# ------------------------------------------------------------------------------- the blocks

# Each block's name: (its committed table, the table's contract, what makes the text).
BLOCKS: dict[str, tuple[str, object, Callable[[pd.DataFrame], str]]] = {
    "speed_accuracy_coverage": ("speed_accuracy.csv", SPEED_ACCURACY, speed_accuracy_coverage),
    "speed_accuracy_default": ("speed_accuracy.csv", SPEED_ACCURACY, speed_accuracy_default),
    "collapse_slope_coverage": (
        "collapse_estimators.csv",
        COLLAPSE_ESTIMATORS,
        collapse_slope_coverage,
    ),
    "per_plane_coverage": ("collapse_estimators.csv", COLLAPSE_ESTIMATORS, per_plane_coverage),
    "few_planes_coverage": ("few_planes_coverage.csv", None, few_planes_coverage),
    "contamination_choice": (
        "contamination_choice.csv",
        CONTAMINATION_CHOICE,
        contamination_choice,
    ),
    "detection_trade_rates": ("detection_trade.csv", DETECTION_TRADE, detection_trade_rates),
    "detection_trade_family": ("detection_trade.csv", DETECTION_TRADE, detection_trade_family),
}


def block_text(name: str, benchmarks: Path) -> str:
    """The text of one block, from its table in ``benchmarks``."""
    if name not in BLOCKS:
        raise ValueError(f"unknown generated block '{name}'; known: {', '.join(BLOCKS)}")
    file, contract, make = BLOCKS[name]
    table = read_table(benchmarks / file, contract)
    if "changed" in table.columns:
        table["changed"] = table["changed"].fillna("").astype(str)
    return make(table)


def block_names(text: str) -> list[str]:
    return [m.group("name") for m in _BLOCK.finditer(text)]


def regenerated(text: str, benchmarks: Path) -> str:
    """The document with each of its blocks made anew from ``benchmarks``' tables."""
    return _BLOCK.sub(
        lambda m: m.group("head") + block_text(m.group("name"), benchmarks) + m.group("tail"),
        text,
    )


def stale_blocks(text: str, benchmarks: Path) -> list[str]:
    """The names of the document's blocks whose text is not what their table makes."""
    return [
        m.group("name")
        for m in _BLOCK.finditer(text)
        if m.group("body") != block_text(m.group("name"), benchmarks)
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m fakirplane.report.doc_tables",
        description="Write the documents' study tables from results/benchmarks/ (--check: only "
        "name the tables that differ).",
    )
    parser.add_argument("--check", action="store_true")
    parser.add_argument("--root", type=Path, default=Path("."), help="the repository's root")
    args = parser.parse_args(argv)
    benchmarks = args.root / BENCHMARKS
    missing = [str(p) for p in (*DOCUMENTS, BENCHMARKS) if not (args.root / p).exists()]
    if missing:
        print(
            f"not the repository's root: {args.root.resolve()} has no {', '.join(missing)}\n"
            "fix: run from the repository's root, or give it with --root",
            file=sys.stderr,
        )
        return 2
    texts = {d: (args.root / d).read_text(encoding="utf-8") for d in DOCUMENTS}
    # every marker that names no block, in every document, before anything is written
    unknown = [
        f"{document}: unknown generated block '{name}'"
        for document, text in texts.items()
        for name in block_names(text)
        if name not in BLOCKS
    ]
    if unknown:
        print(
            "\n".join(unknown) + f"\nfix: name one of {', '.join(BLOCKS)} in both markers",
            file=sys.stderr,
        )
        return 2
    n_stale = 0
    for document, text in texts.items():
        stale = stale_blocks(text, benchmarks)
        if not stale:
            continue
        n_stale += len(stale)
        if not args.check:
            write_text(args.root / document, regenerated(text, benchmarks))
        one = len(stale) == 1
        verb = ("differs" if one else "differ") if args.check else "written anew"
        tables = f"{noun_for(len(stale), 'table')} {', '.join(stale)}"
        print(f"{document}: {tables} {verb} from {BENCHMARKS}/", file=sys.stderr)
    return 1 if n_stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
