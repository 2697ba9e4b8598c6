"""dataset.yaml: what was poured on which plane, checked against its schema and across keys.

The format is documented in raw_data/README.md; the schema is the package's
assets/dataset.schema.yaml. Every problem of a file is reported at once, with its line.
"""

from __future__ import annotations

import datetime as _dt
import difflib
import math

import yaml

from ..errors import InputError, Problem
from ..resources import SAFE_LOADER, dataset_schema
from .plausibility import plane_problems
from .yamlsafe import in_file_order, key_lines, yaml_line, yaml_problems


def schema_defaults() -> dict:
    """Defaults the schema declares, e.g. {'balance_resolution_g': 0.1, ...}."""
    return {k: v["default"] for k, v in dataset_schema()["properties"].items() if "default" in v}


def _unknown_keys(data: dict, props: dict, filename: str, lines: dict) -> list[Problem]:
    problems = []
    for extra in sorted(set(data) - set(props)):
        close = difflib.get_close_matches(extra, list(props), n=1, cutoff=0.6)
        fix = (
            f"did you mean '{close[0]}'?"
            if close
            else "remove it, or use 'notes:' for free text; known keys: " + ", ".join(props)
        )
        problems.append(
            Problem(filename, f"unknown key '{extra}'", fix, line=lines.get(extra), key=extra)
        )
    return problems


def _missing_keys(err, data: dict, props: dict, filename: str, lines: dict) -> list[Problem]:
    problems = []
    missing = [k for k in err.validator_value if k not in data]
    in_then = "then" in err.schema_path
    for k in missing:
        why = " (synthetic: true requires generator, generator_version and seed)" if in_then else ""
        hint = props.get(k, {}).get("description", "")
        problems.append(
            Problem(
                filename,
                f"required key '{k}' is missing{why}",
                f"add a line '{k}: ...' ({hint})",
                line=lines.get("synthetic") if in_then else None,
                key=k,
            )
        )
    return problems


def _wrong_type(err, key: str, desc: str, filename: str, line) -> Problem:
    want = err.validator_value
    want = " or ".join(want) if isinstance(want, list) else want
    fix = f"give {key} as a {want} ({desc})"
    if "string" in str(want) and isinstance(err.instance, int | float):
        fix = f'write the value in quotes, e.g. {key}: "{err.instance}"'
    elif "number" in str(want) and isinstance(err.instance, str):
        fix = (
            f"write a plain number without quotes or unit ({desc}); exponents need a "
            "decimal point in YAML, e.g. 1.0e-5"
        )
    return Problem(
        filename, f"'{key}' must be a {want}, not {err.instance!r}", fix, line=line, key=key
    )


def _out_of_range(err, key: str, desc: str, spec: dict, filename: str, line) -> Problem:
    lo = spec.get("minimum", spec.get("exclusiveMinimum"))
    hi = spec.get("maximum", spec.get("exclusiveMaximum"))
    lo_txt = (">" if "exclusiveMinimum" in spec else ">=") + f" {lo}"
    hi_txt = ("<" if "exclusiveMaximum" in spec else "<=") + f" {hi}"
    return Problem(
        filename,
        f"'{key}' = {err.instance} is outside the physical range ({lo_txt} and {hi_txt})",
        f"check the value and its unit: {desc}",
        line=line,
        key=key,
    )


def _schema_problems(data: dict, filename: str, lines: dict[str, int]) -> list[Problem]:
    import jsonschema

    schema = dataset_schema()
    props = schema["properties"]
    validator = jsonschema.Draft202012Validator(schema)
    problems = []
    for err in sorted(validator.iter_errors(data), key=lambda e: (list(e.path), e.validator)):
        key = str(err.path[0]) if err.path else None
        line = lines.get(key) if key else None
        desc = props.get(key, {}).get("description", "") if key else ""
        v = err.validator
        if v == "additionalProperties":
            problems += _unknown_keys(data, props, filename, lines)
        elif v == "required":
            problems += _missing_keys(err, data, props, filename, lines)
        elif v == "type":
            problems.append(_wrong_type(err, key, desc, filename, line))
        elif v in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            problems.append(_out_of_range(err, key, desc, props.get(key, {}), filename, line))
        elif v == "enum":
            problems.append(
                Problem(
                    filename,
                    f"'{key}' = {err.instance!r} is not one of {err.validator_value}",
                    f"use one of {err.validator_value} ({desc})",
                    line=line,
                    key=key,
                )
            )
        elif v == "minLength":
            problems.append(
                Problem(filename, f"'{key}' is empty", f"write {desc}", line=line, key=key)
            )
        elif v in ("if", "allOf"):
            continue  # the failing "then" branch is reported as its own "required" error
        elif not key:
            problems.append(Problem(filename, err.message, "see the dataset schema"))
        else:
            problems.append(
                Problem(filename, f"'{key}': {err.message}", f"{desc}", line=line, key=key)
            )
    return problems


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _cross_problems(data: dict, filename: str, lines: dict[str, int]) -> list[Problem]:
    """Checks that involve more than one key, or that JSON schema cannot express (NaN, inf)."""
    problems = []
    for key, value in data.items():
        if isinstance(value, float) and not math.isfinite(value):
            problems.append(
                Problem(
                    filename,
                    f"'{key}' is {value}, not a finite number",
                    f"write the measured value of {key}, or remove the line if it is optional",
                    line=lines.get(key),
                    key=key,
                )
            )
    d, s = data.get("nail_diameter_mm"), data.get("nail_spacing_mm")
    if (d is None) != (s is None):
        given, absent = (
            ("nail_diameter_mm", "nail_spacing_mm")
            if s is None
            else ("nail_spacing_mm", "nail_diameter_mm")
        )
        problems.append(
            Problem(
                filename,
                f"'{given}' is given but '{absent}' is not: a plane has both nails and a spacing, "
                "or neither",
                f"add '{absent}', or set both to null for a plane without nails",
                line=lines.get(given),
                key=given,
            )
        )
    elif _is_number(d) and _is_number(s) and d > 0 and s <= d:
        problems.append(
            Problem(
                filename,
                f"nail_spacing_mm = {s} is not larger than nail_diameter_mm = {d}: the nails "
                "would overlap",
                "nail_spacing_mm is the centre-to-centre distance of neighbouring nails; "
                "check both values and their units",
                line=lines.get("nail_spacing_mm"),
                key="nail_spacing_mm",
            )
        )
    g, gsd = data.get("grain_diameter_mm"), data.get("grain_diameter_sd_mm")
    if _is_number(g) and _is_number(gsd) and gsd >= g > 0:
        problems.append(
            Problem(
                filename,
                f"grain_diameter_sd_mm = {gsd} is not smaller than grain_diameter_mm = {g}",
                "grain_diameter_sd_mm is the spread of the sizes in mm (typically 0.1 d_g)",
                line=lines.get("grain_diameter_sd_mm"),
                key="grain_diameter_sd_mm",
            )
        )
    return problems


def parse_metadata(text: str, filename: str) -> dict:
    """Parse and validate the text of a dataset.yaml; return the metadata with defaults filled.

    Raises InputError listing every problem of the file (syntax, anchors/aliases, size, unknown
    or missing keys, types, physical ranges, nail and synthetic cross checks).
    """
    text = text.removeprefix("\ufeff")
    node, problems = yaml_problems(text, filename)
    if node is None:
        raise InputError(problems, title=f"invalid {filename}")
    try:
        data = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as error:  # e.g. an unknown tag: composing accepts it, constructing not
        what = getattr(error, "problem", None) or str(error).splitlines()[0]
        problems.append(
            Problem(
                filename,
                f"not valid YAML: {what}",
                "remove tags such as '!!python/...'",
                line=yaml_line(error),
            )
        )
        raise InputError(problems, title=f"invalid {filename}") from None
    lines = key_lines(node)
    # YAML turns unquoted 2012-03-01 into a date; the schema wants text, so accept it as written.
    data = {str(k): v.isoformat() if isinstance(v, _dt.date) else v for k, v in data.items()}
    problems += _schema_problems(data, filename, lines)
    problems += _cross_problems(data, filename, lines)
    if not problems:  # units are judged once the values themselves are valid
        problems += plane_problems(data, filename, lines)
    problems = in_file_order(problems)
    if problems:
        raise InputError(problems, title=f"invalid {filename}")
    metadata = dict(data)
    for key, value in schema_defaults().items():
        metadata.setdefault(key, value)
    # Optional without a default: None says the log does not state it (it is then estimated).
    metadata.setdefault("packing_fraction_sd", None)
    for key in (
        "grain_diameter_mm",
        "grain_density_kg_m3",
        "packing_fraction",
        "plane_length_mm",
        "plane_width_mm",
        "balance_resolution_g",
        "angle_resolution_deg",
    ):
        metadata[key] = float(metadata[key])
    for key in ("nail_diameter_mm", "nail_spacing_mm", "packing_fraction_sd"):
        if metadata.get(key) is not None:
            metadata[key] = float(metadata[key])
    return metadata
