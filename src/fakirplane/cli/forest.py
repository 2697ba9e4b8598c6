"""``python -m fakirplane forest``: the forest design calculator on the command line.

Reads the bare-bottom fits and the collapse summary (or takes them as options), prints the
report of ``science.forest.calculator.scenario_result`` as text or JSON, and writes the figure if
asked. Exit codes: 0 success, 2 bad input (one message, no traceback).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..domain import LATTICES
from ..science.forest.inputs import CURVES  # light: no numpy behind it

BOTTOM_KEYS = ("theta1_deg", "theta2_deg", "lambda_mm")


def _bottom_dest(key: str, curve: str) -> str:
    """The option attribute of one bare-bottom parameter: theta1_deg, start -> theta1_start_deg."""
    quantity, unit = key.split("_")
    return f"{quantity}_{curve}_{unit}"


def _bottom_option(key: str, curve: str) -> str:
    """theta1_deg, start -> --theta1-start-deg."""
    return "--" + _bottom_dest(key, curve).replace("_", "-")


# Input key -> the option it was typed as, so that each problem names the option to fix.
LABELS = {
    "obstacle_diameter_mm": "--obstacle-diameter-mm",
    "spacing_mm": "--spacing-mm",
    "grain_diameter_mm": "--grain-diameter-mm",
    "lattice": "--lattice",
    "alpha": "--alpha",
    "alpha_sd": "--alpha-sd",
    "angles_deg": "--angles-deg",
    "thickness_mm": "--thickness-mm",
    "slope": "--collapse-slope",
    "slope_ci95": "--collapse-slope-ci",
    **{f"{k}:{c}": _bottom_option(k, c) for k in BOTTOM_KEYS for c in CURVES},
    "start": "--theta1-start-deg/--theta2-start-deg/--lambda-start-mm",
    "stop": "--theta1-stop-deg/--theta2-stop-deg/--lambda-stop-mm",
}

EPILOG = """\
All lengths are in millimetres (a 0.2 m trunk is --obstacle-diameter-mm 200), angles in degrees.

Bottom parameters: either --dataset ID (a plane without nails in --fits, default
results/tables/fits.csv) or all six of --theta1-start-deg --theta2-start-deg --lambda-start-mm
--theta1-stop-deg --theta2-stop-deg --lambda-stop-mm.  Collapse slope: either --collapse
(default results/collapse.json) or --collapse-slope with --collapse-slope-ci LO HI.
When --grain-diameter-mm differs from the dataset's grain size, lambda is scaled in
proportion (lambda ~ d_g, the paper's Fig. 3b) and theta1, theta2 are kept, as the output notes.

Limits: the paper covers 1.5 <= D/d_g <= 15, 4 <= (Delta-D)/d_g <= 100 and h/d_g <= 20 on a
square lattice; outside, the output says so and flags "extrapolation": true.

Exit codes: 0 success, 2 bad input (one message, no traceback).

Example:
  python -m fakirplane forest --obstacle-diameter-mm 200 --spacing-mm 4000 \\
      --grain-diameter-mm 50 --dataset dg0.75_bottom --thickness-mm 500 --figure forest.pdf
"""

FIGURE_SUFFIXES = (".pdf", ".png", ".svg")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "forest",
        help="forest design calculator: stabilisation by obstacles, eqs. 3-6",
        description="How much a forest of obstacles (trunks, piles, nails) stabilises a granular "
        "layer on a slope: eqs. (3)-(6) of Benito et al., EPL 100, 34004 (2012).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    g = p.add_argument_group("forest and grains (mm)")
    g.add_argument(
        "--obstacle-diameter-mm",
        type=float,
        required=True,
        metavar="D",
        help="obstacle (trunk, pile, nail) diameter D",
    )
    g.add_argument(
        "--spacing-mm",
        type=float,
        required=True,
        metavar="DELTA",
        help="centre-to-centre distance of nearest neighbours",
    )
    g.add_argument(
        "--lattice",
        default="square",
        choices=LATTICES,
        help="obstacle lattice: square (the paper's) or triangular (density "
        "2/(sqrt(3) Delta^2), beyond the paper; flagged)",
    )
    g.add_argument(
        "--grain-diameter-mm",
        type=float,
        metavar="D_G",
        help="grain diameter (default: the dataset's)",
    )
    b = p.add_argument_group("bare-bottom parameters")
    b.add_argument(
        "--fits",
        type=Path,
        default=Path("results/tables/fits.csv"),
        metavar="CSV",
        help="fits table (default: %(default)s)",
    )
    b.add_argument("--dataset", metavar="ID", help="id of a plane without nails in the fits table")
    for curve in CURVES:
        for key, metavar, what in (
            ("theta1_deg", "DEG", "theta1 (thick-layer angle)"),
            ("theta2_deg", "DEG", "theta2 (thin-layer angle)"),
            ("lambda_mm", "MM", "lambda"),
        ):
            b.add_argument(
                _bottom_option(key, curve),
                type=float,
                metavar=metavar,
                help=f"{what} of the {curve} curve",
            )
    c = p.add_argument_group("collapse (Fig. 6) and drag coefficient")
    c.add_argument(
        "--collapse",
        type=Path,
        default=Path("results/collapse.json"),
        metavar="JSON",
        help="collapse summary (default: %(default)s)",
    )
    c.add_argument("--collapse-slope", type=float, help="slope alpha h_s / d_g (paper: 5.5)")
    c.add_argument(
        "--collapse-slope-ci",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help="95%% CI of the slope",
    )
    c.add_argument("--alpha", type=float, help="drag coefficient alpha (default 5)")
    c.add_argument("--alpha-sd", type=float, help="its standard deviation (default 1)")
    o = p.add_argument_group("output")
    o.add_argument(
        "--angles-deg",
        type=float,
        nargs="+",
        metavar="THETA",
        help="angles of the h(theta) table (default: a grid over theta1..theta2)",
    )
    o.add_argument(
        "--thickness-mm",
        type=float,
        nargs="+",
        metavar="H",
        help="thicknesses at which to give theta(h) with and without the forest",
    )
    o.add_argument("--json", action="store_true", help="print JSON instead of text")
    o.add_argument("--figure", type=Path, metavar="PATH", help="write the figure (pdf, png, svg)")
    p.set_defaults(run=run)


def _input_error(where: str, message: str, fix: str, title: str, column: str | None = None):
    from ..errors import InputError, Problem

    return InputError([Problem(where, message, fix, None, column)], title)


def _read_collapse(path: Path) -> dict:
    """The collapse summary: a JSON object with at least slope and slope_ci95."""
    import json

    from ..errors import InputError, Problem
    from ..io.files import read_json

    where = str(path)
    if not path.is_file():
        fix = "build it (make paper) or give --collapse-slope and --collapse-slope-ci"
        raise _input_error(where, "file not found", fix, "missing input")
    try:
        data = read_json(path)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise _input_error(where, f"not valid JSON: {err}", "rebuild it", "bad input") from None
    missing = [k for k in ("slope", "slope_ci95") if not isinstance(data, dict) or k not in data]
    if missing:
        raise InputError(
            [Problem(where, f"missing key {k!r}", "rebuild it", None, k) for k in missing],
            "bad input",
        )
    return data


def _read_bottom(path: Path, dataset_id: str) -> dict:
    """The bare-bottom parameters of one dataset of the fits table."""
    import pandas as pd

    from ..io.files import read_table
    from ..science.forest.calculator import bottom_from_fits

    where = str(path)
    if not path.is_file():
        fix = "build it (make paper) or give the six bottom parameters directly"
        raise _input_error(where, "file not found", fix, "missing input")
    try:
        fits = read_table(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise _input_error(
            where, f"cannot read the table: {err}", "rebuild it", "bad input"
        ) from None
    need = {"dataset", "curve", "theta1_deg", "theta2_deg", "lambda_mm"}
    if not need <= set(fits.columns):
        missing = ", ".join(sorted(need - set(fits.columns)))
        raise _input_error(where, f"missing columns: {missing}", "rebuild it", "bad input")
    return bottom_from_fits(fits, dataset_id, where=where)


def _command_line_problems(args: argparse.Namespace, given: int) -> list:
    """Options that do not go together: the bottom from a dataset or given, and the slope."""
    from ..errors import Problem

    problems = []
    if args.dataset and given:
        problems.append(
            Problem(
                "command line: --dataset",
                "both --dataset and direct bottom parameters were given",
                "give one or the other",
            )
        )
    elif not args.dataset and given != 6:
        problems.append(
            Problem(
                "command line: --dataset",
                f"the bare-bottom parameters are missing or incomplete ({given} of 6 given)",
                "give --dataset ID, or "
                "all of --theta1-/--theta2-{start,stop}-deg and "
                "--lambda-{start,stop}-mm",
            )
        )
    if (args.collapse_slope is None) != (args.collapse_slope_ci is None):
        problems.append(
            Problem(
                "command line: --collapse-slope",
                "--collapse-slope and --collapse-slope-ci go together",
                "give both, or neither to read --collapse",
            )
        )
    return problems


def _inputs_from_args(args: argparse.Namespace) -> tuple[dict, dict, dict]:
    """(scenario, bottom, collapse) of ``science.forest.calculator.scenario_result``, from the
    options."""
    from ..errors import InputError

    direct = {
        curve: {k: getattr(args, _bottom_dest(k, curve)) for k in BOTTOM_KEYS} for curve in CURVES
    }
    given = sum(v is not None for c in direct.values() for v in c.values())
    problems = _command_line_problems(args, given)
    if problems:
        raise InputError(problems, "invalid command line")

    if args.dataset:
        bottom = _read_bottom(args.fits, args.dataset)
    else:
        bottom = {"source": "given directly", "grain_diameter_mm": None, **direct}
    if args.collapse_slope is not None:
        collapse = {"slope": args.collapse_slope, "slope_ci95": list(args.collapse_slope_ci)}
    else:
        collapse = _read_collapse(args.collapse)
    scenario = {
        "obstacle_diameter_mm": args.obstacle_diameter_mm,
        "spacing_mm": args.spacing_mm,
        "lattice": args.lattice,
    }
    optional = {
        "grain_diameter_mm": args.grain_diameter_mm,
        "alpha": args.alpha,
        "alpha_sd": args.alpha_sd,
        "angles_deg": args.angles_deg,
        "thickness_mm": args.thickness_mm,
    }
    scenario.update({k: val for k, val in optional.items() if val is not None})
    return scenario, bottom, collapse


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..science.forest.calculator import scenario_result

    try:
        scenario, bottom, collapse = _inputs_from_args(args)
        result = scenario_result(scenario, bottom, collapse, where="command line", labels=LABELS)
        if args.figure is not None:
            if args.figure.suffix.lower() not in FIGURE_SUFFIXES:
                raise _input_error(
                    "command line: --figure",
                    f"unsupported figure type {args.figure.suffix!r}",
                    "use .pdf, .png or .svg",
                    "invalid command line",
                )
            from ..io.files import save_figure_as
            from ..report.forest_figure import forest_figure

            save_figure_as(forest_figure(result), args.figure)
    except InputError as err:
        print(err.render(), file=sys.stderr)
        return 2
    from ..report.forest_text import format_text, result_to_json

    sys.stdout.write(result_to_json(result) if args.json else format_text(result))
    return 0
