"""Command-line entry point: ``python -m fakirplane <command> ...``.

Each command lives in its own module and is imported only when asked for, so that one command's
dependencies (matplotlib, pandas) never slow down or break another.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

# command -> (module exposing main(argv) -> int, one-line summary)
COMMANDS = {
    "forest": (
        "fakirplane.forest",
        "forest design calculator: stabilisation by obstacles, eqs. 3-6",
    ),
    "bench": ("fakirplane.bench", "virtual bench: simulate avalanche logs from a parameter file"),
}

USAGE = "usage: python -m fakirplane <command> [options]   (python -m fakirplane <command> --help)"


def _help() -> str:
    lines = [USAGE, "", "commands:"]
    lines += [f"  {name:8} {summary}" for name, (_, summary) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_help())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"fakirplane: unknown command {name!r}\n\n{_help()}", file=sys.stderr)
        return 2
    module_name = COMMANDS[name][0]
    if importlib.util.find_spec(module_name) is None:
        print(
            f"fakirplane: the {name!r} command is not available in this installation "
            f"({module_name} is missing)",
            file=sys.stderr,
        )
        return 2
    entry = getattr(importlib.import_module(module_name), "main", None)
    if entry is None:
        print(f"fakirplane: {module_name} has no main(argv) entry point", file=sys.stderr)
        return 2
    code = entry(rest)
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
