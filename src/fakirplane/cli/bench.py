"""``python -m fakirplane bench``: write synthetic avalanche logs from a bench parameter file."""

from __future__ import annotations

import argparse
import sys


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="virtual bench: simulate avalanche logs from a parameter file",
        description="Virtual bench: write synthetic avalanche logs (dataset.yaml, avalanches.csv, "
        "truth.json) from a parameter file. The same file and seed give the same bytes.",
    )
    parser.add_argument("params", help="parameter file, e.g. config/bench/paper.yaml")
    parser.add_argument("--out", default="raw_data", help="output folder (default: raw_data)")
    parser.add_argument("--only", nargs="*", help="dataset ids to write (default: all)")
    parser.add_argument(
        "--jobs",
        type=int,
        default=0,
        metavar="N",
        help="processes (default 0: every available core); the bytes do not depend on it",
    )
    parser.add_argument(
        "--traces",
        nargs="?",
        const="",
        metavar="OPTIONS.yaml",
        help="write each dataset as balance and tilt traces (runs.csv, traces/) instead of an "
        "event table; optionally a YAML mapping of trace options (bench/traces.py, "
        "TRACE_DEFAULTS)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..bench import generate
    from ..errors import InputError

    try:
        traces = None if args.traces is None else _trace_options(args.traces)
        written = generate(
            args.params, args.out, args.only, jobs=args.jobs, quiet=args.quiet, traces=traces
        )
    except InputError as error:
        print(error.render(), file=sys.stderr)
        return 1
    print(f"wrote {len(written)} datasets to {args.out}")
    return 0


def _trace_options(path: str) -> dict:
    """The trace options of a YAML file ("" : the defaults)."""
    if not path:
        return {}
    import yaml

    from ..errors import InputError, Problem
    from ..io.yamlsafe import yaml_syntax_problem
    from ..resources import safe_load

    try:
        with open(path, encoding="utf-8") as handle:
            options = safe_load(handle.read()) or {}
    except OSError as error:
        raise InputError([Problem(path, f"cannot read the trace options: {error}")]) from None
    except yaml.YAMLError as error:
        what = "the trace options are not valid YAML"
        raise InputError([yaml_syntax_problem(path, error, what=what)]) from None
    if not isinstance(options, dict):
        raise InputError([Problem(path, "trace options must be a mapping of option: value")])
    return options
