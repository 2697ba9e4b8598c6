"""The one command line, ``python -m fakirplane <command>``: one parser, one subcommand each.

Every subcommand lives in a module of this package exposing ``add_parser(subparsers)`` (which
registers its options and ``set_defaults(run=run)``) and ``run(args) -> int``. Those modules
import only argparse at the top, so ``--help`` is instant and one command's heavy dependencies
(pandas, matplotlib, scipy) never slow down another; ``run`` imports what it uses.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# command -> module; the order is the order of the help text.
COMMANDS = {
    "check": "fakirplane.cli.check",
    "forest": "fakirplane.cli.forest",
    "plan": "fakirplane.cli.plan",
    "bench": "fakirplane.cli.bench",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m fakirplane",
        description="fakirplane: the stability of a granular layer on an inclined fakir plane.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="<command>", required=True)
    for module in COMMANDS.values():
        importlib.import_module(module).add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run the subcommand; its exit status (argparse: 2 on bad use)."""
    from ..parallel import limit_blas_threads

    limit_blas_threads()  # before any subcommand imports numpy
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    return int(args.run(args) or 0)
