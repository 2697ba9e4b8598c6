"""Hardened YAML: syntax, size, nesting, anchors and duplicate keys checked before anything is
built, so a malformed or hostile dataset.yaml gets a message instead of a crash or a bomb."""

from __future__ import annotations

import yaml

from ..errors import Problem
from ..resources import SAFE_LOADER, dataset_schema

MAX_METADATA_BYTES = 1_000_000
MAX_FLOW_DEPTH = 32
MAX_METADATA_LINES = 2000


def in_file_order(problems: list[Problem]) -> list[Problem]:
    """Drop repeats; file-level problems first, then by line (stable within a line)."""
    unique = list(dict.fromkeys(problems))
    return sorted(unique, key=lambda p: -1 if p.line is None else p.line)


def yaml_line(error: yaml.YAMLError) -> int | None:
    mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
    return mark.line + 1 if mark is not None else None


def yaml_syntax_problem(
    filename: str, error: yaml.YAMLError, fix: str = "fix the syntax", what: str = "not valid YAML"
) -> Problem:
    """A YAML file the parser refused, as one Problem: the file, the line, and what the parser
    found wrong in one line ("did not find expected ',' or ']'"), not its several-line report."""
    complaint = getattr(error, "problem", None) or str(error).splitlines()[0]
    return Problem(filename, f"{what}: {complaint}", fix, line=yaml_line(error))


def _flow_depth(text: str) -> int:
    """Deepest nesting of YAML flow brackets, counted naively (quotes ignored)."""
    depth = deepest = 0
    for char in text:
        if char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth = max(0, depth - 1)
    return deepest


def _size_problems(text: str, filename: str) -> list[Problem]:
    """A file far too large, too long or too deeply nested to be a dataset.yaml."""
    size = len(text.encode("utf-8"))
    if size > MAX_METADATA_BYTES:
        return [
            Problem(
                filename,
                f"file is {size} bytes; a dataset.yaml is a few hundred (limit "
                f"{MAX_METADATA_BYTES})",
                "check that the right file was saved as dataset.yaml",
            )
        ]
    n_lines = text.count("\n") + 1
    if n_lines > MAX_METADATA_LINES:
        return [
            Problem(
                filename,
                f"file has {n_lines} lines; a dataset.yaml has a few dozen (limit "
                f"{MAX_METADATA_LINES})",
                "check that the right file was saved as dataset.yaml; long notes belong in a "
                "README beside it",
            )
        ]
    if _flow_depth(text) > MAX_FLOW_DEPTH:
        # pure-Python YAML slows down badly on deep nesting; a flat file never has any
        return [
            Problem(
                filename,
                f"values are nested more than {MAX_FLOW_DEPTH} levels deep ('[' or '{{')",
                "dataset.yaml is a flat list of 'key: value' lines",
            )
        ]
    return []


def yaml_problems(text: str, filename: str) -> tuple[yaml.Node | None, list[Problem]]:
    """Syntax, size, anchors/aliases and duplicate keys, before anything is constructed."""
    too_big = _size_problems(text, filename)
    if too_big:
        return None, too_big
    problems = []
    try:
        # Scanning events first means an alias "bomb" is refused before it is ever expanded.
        for event in yaml.parse(text, Loader=SAFE_LOADER):
            anchor = getattr(event, "anchor", None)
            if isinstance(event, yaml.AliasEvent) or anchor is not None:
                kind = "alias '*" if isinstance(event, yaml.AliasEvent) else "anchor '&"
                problems.append(
                    Problem(
                        filename,
                        f"YAML {kind}{anchor}' is not allowed in dataset.yaml",
                        "write every value out in full (no '&name' anchors or '*name' aliases)",
                        line=event.start_mark.line + 1,
                    )
                )
        if problems:
            return None, problems
        node = yaml.compose(text, Loader=SAFE_LOADER)
    except RecursionError:
        return None, [
            Problem(
                filename,
                "values are nested too deeply",
                "dataset.yaml is a flat list of 'key: value' lines",
            )
        ]
    except yaml.YAMLError as error:
        fix = "fix the syntax: one 'key: value' per line; quote text containing ':' or '#'"
        return None, [yaml_syntax_problem(filename, error, fix)]
    if node is None:
        return None, [
            Problem(
                filename,
                "file is empty",
                "write the required keys: " + ", ".join(dataset_schema()["required"]),
            )
        ]
    if not isinstance(node, yaml.MappingNode):
        return None, [
            Problem(
                filename,
                "the top level is not a mapping of 'key: value' lines",
                "write one 'key: value' per line, e.g. 'grain_diameter_mm: 0.75'",
                line=node.start_mark.line + 1,
            )
        ]
    seen: dict[str, int] = {}
    for key_node, _ in node.value:
        key = str(key_node.value)
        line = key_node.start_mark.line + 1
        if key in seen:
            problems.append(
                Problem(
                    filename,
                    f"key '{key}' appears twice (first on line {seen[key]})",
                    "keep one of the two lines",
                    line=line,
                    key=key,
                )
            )
        else:
            seen[key] = line
    return node, problems


def key_lines(node: yaml.MappingNode) -> dict[str, int]:
    return {str(k.value): k.start_mark.line + 1 for k, _ in node.value}
