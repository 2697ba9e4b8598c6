"""The workflow config's keys against its schema, before Snakemake's validate.

A misspelt key would otherwise stop the run with the validator's message, which prints the
whole schema (623 lines for one key). Here every key the schema does not know, at any depth
where the schema lists its keys, is named with the closest valid key (difflib) and where it
sits (e.g. ``forest.reference_grain_diametr_mm``); validate then checks the values.
"""

from __future__ import annotations

import difflib
from pathlib import Path

from .errors import InputError, Problem
from .resources import safe_load


def _known_keys(spec: dict) -> dict | None:
    """The keys an object of the schema may have, when it lists them and allows no others."""
    if spec.get("type") == "object" and spec.get("additionalProperties") is False:
        return spec.get("properties", {})
    return None


def unknown_keys(config: dict, schema: dict, source: str, prefix: str = "") -> list[Problem]:
    """Every key of ``config`` that ``schema`` does not allow, with the closest valid one."""
    known = _known_keys(schema)
    if known is None or not isinstance(config, dict):
        return []
    problems = []
    for key, value in config.items():
        where = f"{prefix}{key}"
        if key in known:
            problems += unknown_keys(value, known[key], source, prefix=f"{where}.")
            continue
        close = difflib.get_close_matches(str(key), list(known), n=1, cutoff=0.6)
        fix = (
            f"did you mean '{prefix}{close[0]}'?"
            if close
            else "remove it; valid keys here: " + ", ".join(f"{prefix}{k}" for k in known)
        )
        problems.append(Problem(source, f"unknown config key '{where}'", fix))
    return problems


def check_keys(config: dict, schema_file: str | Path, source: str = "config") -> None:
    """Raise InputError naming every unknown key of the config (see unknown_keys)."""
    schema = safe_load(Path(schema_file).read_text(encoding="utf-8"))
    problems = unknown_keys(config, schema, source)
    if problems:
        raise InputError(problems, title="unknown config keys")
