"""``python -m fakirplane plan``: the experiment planner on the command line.

Reads a design from options (or a YAML file with the keys of a config scenario, the options
overriding it), the priors from results/priors.json where it exists (any prior given as an
option overrides the fitted one), prints the plan of ``study.planning.plan`` as text or JSON,
and writes the figure and the precision table if asked.
Exit codes: 0 success, 2 bad input (one message, no traceback).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

CURVES = ("start", "stop")
PRIOR_OPTIONS = (
    ("theta1_deg", "DEG", "theta1"),
    ("theta2_deg", "DEG", "theta2"),
    ("lambda_over_d", "RATIO", "lambda / d_g"),
)

# Scenario key -> the option it is typed as, so that each problem names the option to fix.
LABELS = {
    "grain_diameters_mm": "--grain-diameters-mm",
    "planes": "--plane",
    "runs_per_dataset": "--runs",
    "runs_by_grain": "--runs-for-grain",
    "h0_over_d": "--h0-over-d",
    "max_tilt_deg": "--max-tilt-deg",
    "angle_resolution_deg": "--angle-resolution-deg",
    "balance_resolution_g": "--balance-resolution-g",
    "packing_fraction_sd": "--packing-fraction-sd",
    "target_slope_sd": "--target-slope-sd",
    "target_theta1_sd_deg": "--target-theta1-sd-deg",
    "check_replicates": "--check",
    "check_runs": "--check-runs",
    "priors": "--fitted (or the prior options)",
    "priors.collapse_slope": "--collapse-slope",
    "priors.tau": "--tau",
    **{
        f"priors.{c}.{k}": f"--{k.split('_')[0]}-{c}-{'-'.join(k.split('_')[1:])}"
        for c in CURVES
        for k, _, _ in PRIOR_OPTIONS
    },
}

DEFAULT_SEED = 20140110  # the config's planning.seed

EPILOG = """\
Lengths in millimetres, angles in degrees.  The design is a scenario of the config (--scenario),
a YAML file of the same keys (--design, see config/README.md, planning.scenarios), or options;
options override the file.  Every grain size is measured on the plane without nails and on each
--plane.  The priors (the truth assumed) come from --fitted (default results/priors.json,
the likelihood of the whole experiment), interpolated in log d_g, unless given:
--theta1-start-deg, --theta2-start-deg, --lambda-start-over-d (and the same for stop),
--collapse-slope, --tau.

The fast answer is the expected Fisher information under the virtual bench's noise model;
--check N adds N replicates simulated by the bench and analysed by the reported estimator
(about 2 s each for the bundled design, on every core: --jobs), with their RMSE and coverage
beside the prediction.

Exit codes: 0 success, 2 bad input (one message, no traceback).

Examples:
  python -m fakirplane plan --scenario paper --check 0     # the bundled design, fast answer
  python -m fakirplane plan --grain-diameters-mm 0.5 0.75 1 --plane 2 7.0711 --runs 8 \\
      --target-slope-sd 0.1 --check 50 --figure plan.pdf
"""


def _prior_dest(key: str, curve: str) -> str:
    quantity, rest = key.split("_", 1)
    return f"{quantity}_{curve}_{rest}"


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "plan",
        help="experiment planner: runs, grain sizes and spacings for a target precision",
        description="Plan the next experiment: the precision a design of runs, grain sizes and "
        "nail spacings buys for the collapse slope, theta1(Delta) and h_c, predicted from the "
        "Fisher information and checked by simulated replicates.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _design_arguments(p.add_argument_group("design"))
    _prior_arguments(p.add_argument_group("priors (default: the fitted results)"))
    _output_arguments(p.add_argument_group("questions and output"))
    p.set_defaults(run=run)


def _design_arguments(d) -> None:
    d.add_argument("--design", type=Path, metavar="YAML", help="scenario file (config keys)")
    d.add_argument(
        "--scenario",
        metavar="NAME",
        help="a scenario of planning.scenarios in --config (e.g. paper, the bundled design)",
    )
    d.add_argument(
        "--config",
        type=Path,
        default=Path("config/config.yaml"),
        metavar="YAML",
        help="the workflow's configuration, for --scenario (default: %(default)s)",
    )
    d.add_argument("--description", help="a line naming the design")
    d.add_argument("--grain-diameters-mm", type=float, nargs="+", metavar="D_G")
    d.add_argument(
        "--plane",
        type=float,
        nargs=2,
        action="append",
        metavar=("D", "DELTA"),
        help="a fakir plane: nail diameter and spacing (mm); repeat for each",
    )
    d.add_argument("--runs", type=int, metavar="N", help="runs (pours) per dataset")
    d.add_argument(
        "--runs-for-grain",
        type=float,
        nargs=2,
        action="append",
        metavar=("D_G", "N"),
        help="another number of runs for one grain size",
    )
    d.add_argument(
        "--h0-over-d",
        type=float,
        nargs=2,
        metavar=("MIN", "MAX"),
        help="initial thicknesses h0/d_g (default 4 20)",
    )
    d.add_argument("--max-tilt-deg", type=float, metavar="DEG", help="tilt limit (default 45)")
    d.add_argument("--angle-resolution-deg", type=float, metavar="DEG")
    d.add_argument("--balance-resolution-g", type=float, metavar="G")
    d.add_argument("--packing-fraction-sd", type=float, metavar="SD")


def _prior_arguments(r) -> None:
    r.add_argument(
        "--fitted",
        type=Path,
        default=Path("results/priors.json"),
        metavar="JSON",
        help="likelihood of the whole experiment (default: %(default)s)",
    )
    for curve in CURVES:
        for key, metavar, what in PRIOR_OPTIONS:
            r.add_argument(
                LABELS[f"priors.{curve}.{key}"],
                dest=_prior_dest(key, curve),
                type=float,
                metavar=metavar,
                help=f"{what} of the {curve} curve",
            )
    r.add_argument("--collapse-slope", type=float, help="collapse slope (paper: 5.5)")
    r.add_argument("--tau", type=float, help="scatter of the planes about the line, tan theta1")


def _output_arguments(a) -> None:
    a.add_argument("--target-slope-sd", type=float, metavar="SD")
    a.add_argument("--target-theta1-sd-deg", type=float, metavar="DEG")
    a.add_argument(
        "--check",
        type=int,
        metavar="N",
        help="replicates of the checked answer (default: the design file's check_replicates, "
        "else 0: the fast answer only)",
    )
    a.add_argument(
        "--check-runs",
        type=int,
        nargs="+",
        metavar="N",
        help="runs per dataset of the checked replicates (default: the design's)",
    )
    a.add_argument(
        "--seed",
        type=int,
        help=f"seed (default: the --scenario config's planning.seed, else {DEFAULT_SEED})",
    )
    a.add_argument(
        "--jobs",
        type=int,
        default=0,
        metavar="N",
        help="processes for the checked replicates (default 0: every available core)",
    )
    a.add_argument(
        "--quiet", action="store_true", help="no announcement and no progress bar on stderr"
    )
    a.add_argument("--json", action="store_true", help="print JSON instead of text")
    a.add_argument("--figure", type=Path, metavar="PATH", help="write the figure (pdf, png)")
    a.add_argument("--csv", type=Path, metavar="PATH", help="write the precision table")


def _read_yaml(path: Path):
    """A YAML file's content, every problem of its text as one message."""
    from ..errors import InputError, Problem
    from ..io.yamlsafe import yaml_problems
    from ..resources import safe_load

    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(
            [Problem(where, f"cannot read: {err}", "check the path")], "invalid command line"
        ) from None
    _, problems = yaml_problems(text, where)
    if problems:
        raise InputError(problems, "invalid design file")
    return safe_load(text)


def _mapping(value, where: str) -> dict:
    from ..errors import InputError, Problem

    if not isinstance(value, dict):
        raise InputError(
            [Problem(where, "a design is a mapping of scenario keys", "see config/README.md")],
            "invalid command line",
        )
    return dict(value)


# The options that change the design itself (beside the questions asked of it).
_DESIGN_OPTIONS = ("grain_diameters_mm", "planes", "runs_per_dataset", "runs_by_grain",
                   "h0_over_d", "max_tilt_deg", "angle_resolution_deg", "balance_resolution_g",
                   "packing_fraction_sd")  # fmt: skip


def _source(args: argparse.Namespace, given: dict) -> str:
    """Where the plan's scenario came from, as its output says it."""
    if args.design is not None:
        origin = str(args.design)
    elif args.scenario is not None:
        origin = f"{args.config} (planning.scenarios.{args.scenario})"
    else:
        return "the command line's options"
    typed = any(given.get(k) is not None for k in _DESIGN_OPTIONS)
    return f"{origin}, with the command line's options" if typed else origin


def _scenario(args: argparse.Namespace) -> dict:
    """The scenario mapping: the --design file or --scenario, then the options typed."""
    from ..errors import InputError, Problem

    if args.design is not None and args.scenario is not None:
        raise InputError(
            [Problem("command line: --design", "--design and --scenario both given", "give one")],
            "invalid command line",
        )
    scenario = {}
    if args.design is not None:
        scenario = _mapping(_read_yaml(args.design), str(args.design))
    elif args.scenario is not None:
        where = f"{args.config}: planning.scenarios"
        config = _mapping(_read_yaml(args.config), str(args.config))
        scenarios = (config.get("planning") or {}).get("scenarios") or {}
        if args.scenario not in scenarios:
            known = ", ".join(sorted(scenarios)) or "none"
            raise InputError(
                [Problem(where, f"no scenario {args.scenario!r}", f"use one of: {known}")],
                "invalid command line",
            )
        scenario = _mapping(scenarios[args.scenario], f"{where}.{args.scenario}")
        if args.seed is None:
            args.seed = (config.get("planning") or {}).get("seed")
    if args.seed is None:
        args.seed = DEFAULT_SEED
    given = {
        "description": args.description,
        "grain_diameters_mm": args.grain_diameters_mm,
        "planes": None
        if args.plane is None
        else [{"nail_diameter_mm": d, "nail_spacing_mm": s} for d, s in args.plane],
        "runs_per_dataset": args.runs,
        "runs_by_grain": None
        if args.runs_for_grain is None
        else [
            {"grain_diameter_mm": g, "runs": int(n) if n == int(n) else n}
            for g, n in args.runs_for_grain
        ],
        "h0_over_d": args.h0_over_d,
        "max_tilt_deg": args.max_tilt_deg,
        "angle_resolution_deg": args.angle_resolution_deg,
        "balance_resolution_g": args.balance_resolution_g,
        "packing_fraction_sd": args.packing_fraction_sd,
        "target_slope_sd": args.target_slope_sd,
        "target_theta1_sd_deg": args.target_theta1_sd_deg,
        "check_replicates": args.check,
        "check_runs": args.check_runs,
    }
    scenario.update({k: v for k, v in given.items() if v is not None})
    args.scenario_source = _source(args, given)
    direct = {
        c: {
            k: getattr(args, _prior_dest(k, c))
            for k, _, _ in PRIOR_OPTIONS
            if getattr(args, _prior_dest(k, c)) is not None
        }
        for c in CURVES
    }
    direct = {c: v for c, v in direct.items() if v}
    for key in ("collapse_slope", "tau"):
        if getattr(args, key) is not None:
            direct[key] = getattr(args, key)
    if direct:
        scenario["priors"] = direct
    if "grain_diameters_mm" not in scenario or "runs_per_dataset" not in scenario:
        raise InputError(
            [
                Problem(
                    "command line",
                    "the design needs its grain sizes and runs",
                    "give --grain-diameters-mm and --runs (or --design FILE)",
                )
            ],
            "invalid command line",
        )
    return scenario


def _joint(path: Path):
    """results/priors.json as a dict, or None when it does not exist."""
    import json

    from ..errors import InputError, Problem
    from ..io.files import read_json

    if not path.is_file():
        return None
    try:
        return read_json(path)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(
            [Problem(str(path), f"not valid JSON: {err}", "rebuild it")], "bad input"
        ) from None


# Seconds per run (pour) of a checked replicate, per process, for the announcement's estimate:
# 200 replicates of the bundled design (21 datasets, 384 runs) took 147 s on the shared 2-core
# machine with 2 processes (benchmarks/likelihood_speed.py measures the parts).
SECONDS_PER_CHECKED_RUN = 0.0038


def _announcement(design, n_check: int, runs: list[int], jobs: int) -> str:
    from ..parallel import duration_text, resolve_jobs
    from ..study.design import design_datasets
    from ..words import plural

    pours = sum(d["runs"] for n in runs for d in design_datasets(design.with_runs(n)))
    cores = max(1, min(resolve_jobs(jobs), n_check))
    seconds = SECONDS_PER_CHECKED_RUN * pours * n_check / cores
    total = n_check * len(runs)
    return (
        f"{total} checked replicates, about {duration_text(seconds)} on "
        f"{plural(cores, 'core', in_words=False)}; --check 0 for the fast answer only"
    )


def run(args: argparse.Namespace) -> int:
    import time

    from .. import bench
    from ..errors import InputError, Problem
    from ..study.design import check_design
    from ..study.design_check import check_chunk
    from ..study.planning import plan, precision_table

    try:
        scenario = _scenario(args)
        design = check_design(
            scenario, bench.DEFAULTS, _joint(args.fitted), where="command line", labels=LABELS
        )
        design = replace(design, source=args.scenario_source)
        if args.figure and args.figure.suffix.lower() not in (".pdf", ".png"):
            raise InputError(
                [
                    Problem(
                        "command line: --figure",
                        f"unsupported figure type {args.figure.suffix!r}",
                        "use .pdf or .png",
                    )
                ],
                "invalid command line",
            )
        seconds = {}
        records = None
        n_check = scenario.get("check_replicates") or 0
        if n_check:
            started = time.perf_counter()
            import pandas as pd

            runs = scenario.get("check_runs") or [design.runs_per_dataset]
            if not args.quiet:
                print(_announcement(design, n_check, runs, args.jobs), file=sys.stderr)
            records = pd.concat(
                [
                    check_chunk(
                        design.with_runs(n), range(n_check), args.seed, args.jobs, args.quiet
                    )
                    for n in runs
                ],
                ignore_index=True,
            )
            seconds["checked answer"] = time.perf_counter() - started
        started = time.perf_counter()
        result = plan(
            design,
            args.seed,
            scenario.get("target_slope_sd"),
            scenario.get("target_theta1_sd_deg"),
            records,
        )
        seconds["plan (fast answers of every candidate design)"] = time.perf_counter() - started
    except InputError as err:
        print(err.render(), file=sys.stderr)
        return 2
    from ..io.files import save_figure_as, write_table
    from ..report.planning_text import format_text, result_to_json

    if args.figure is not None:
        from ..report.planning_figure import planning_figure
        from ..report.style import STYLE

        save_figure_as(planning_figure(result)[0], args.figure, rc=STYLE)
    if args.csv is not None:
        from ..contracts import PLANNING_PRECISION

        write_table(args.csv, precision_table(result), PLANNING_PRECISION)
    sys.stdout.write(result_to_json(result) if args.json else format_text(result, seconds))
    return 0
