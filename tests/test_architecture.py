"""The architecture's contracts (pyproject.toml, ``[tool.importlinter]``) hold on the package, and
they catch what they are for: in a copy of the package, an upward import, an import between two
of science's stages past their entry points, and a module left out of the layers each break one.
And rules the layers cannot check: every count is written by the count rule (words.plural), no
text hedges a plural with "(s)", and the scripts and benchmarks read YAML with the package's
loader (resources.safe_load).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tokenize
from pathlib import Path

import pytest
from conftest import REPO

LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
LAYERS = "cli -> report -> study -> analysis -> science -> io -> domain -> contracts"
SHARED = "science: its stages above what they share (law, stats, identifiability)"
STAGES = "science's stages meet only at their entry points"


def copy_of_package(work: Path) -> Path:
    shutil.copytree(
        REPO / "src", work / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
    )
    shutil.copy(REPO / "pyproject.toml", work / "pyproject.toml")
    return work


def lint_imports(work: Path) -> subprocess.CompletedProcess:
    # The copy's package first on the path: the contracts are checked on its files.
    env = {**os.environ, "PYTHONPATH": str(work / "src")}
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", "--no-logo"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def verdicts(output: str) -> dict[str, str]:
    """Each contract's name and its verdict (KEPT or BROKEN), as lint-imports lists them."""
    found = {}
    for line in output.splitlines():
        for verdict in ("KEPT", "BROKEN"):
            if line.endswith(f" {verdict}") or f" {verdict} (" in line:
                found[line.split(f" {verdict}")[0].strip()] = verdict
    return found


def test_the_package_keeps_every_contract(tmp_path):
    proc = lint_imports(copy_of_package(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert verdicts(proc.stdout) == {LAYERS: "KEPT", SHARED: "KEPT", STAGES: "KEPT"}, proc.stdout


# (file, line appended, the contracts it breaks, the import the report names)
BREAKS = {
    "science imports report": (
        "science/law.py",
        "from ..report import style  # noqa: E402",
        {LAYERS},
        "fakirplane.science.law -> fakirplane.report.style",
    ),
    "io imports the analysis": (
        "io/files.py",
        "from .. import analysis  # noqa: E402",
        {LAYERS},
        "fakirplane.io.files -> fakirplane.analysis",
    ),
    "the law imports a stage": (
        "science/law.py",
        "from .curves import fits  # noqa: E402",
        # and, through the law every stage imports, a path from each stage to the curves
        {SHARED, STAGES},
        "fakirplane.science.law -> fakirplane.science.curves.fits",
    ),
    "the detector imports the curve fits": (
        "science/detection/detector.py",
        "from ..curves import intervals  # noqa: E402",
        {STAGES},
        "fakirplane.science.detection.detector -> fakirplane.science.curves.intervals",
    ),
    "the likelihood past the curves' entry point": (
        "science/likelihood/series.py",
        "from ..curves import least_squares  # noqa: E402",
        {STAGES},
        "fakirplane.science.likelihood.series -> fakirplane.science.curves.least_squares",
    ),
}


@pytest.mark.parametrize("case", sorted(BREAKS))
def test_an_import_against_the_architecture_breaks_its_contract(tmp_path, case):
    file, line, broken, named = BREAKS[case]
    work = copy_of_package(tmp_path)
    module = work / "src/fakirplane" / file
    module.write_text(module.read_text(encoding="utf-8") + f"\n{line}\n", encoding="utf-8")
    proc = lint_imports(work)
    assert proc.returncode != 0, proc.stdout
    found = verdicts(proc.stdout)
    assert len(found) == 3, proc.stdout
    assert {name for name, verdict in found.items() if verdict == "BROKEN"} == broken, proc.stdout
    assert named in " ".join(proc.stdout.split()), proc.stdout  # lines wrapped at the width


def test_a_module_outside_every_layer_breaks_the_layers(tmp_path):
    work = copy_of_package(tmp_path)
    (work / "src/fakirplane/helpers.py").write_text('"""Unplaced."""\n', encoding="utf-8")
    proc = lint_imports(work)
    assert proc.returncode != 0, proc.stdout
    assert verdicts(proc.stdout)[LAYERS] == "BROKEN", proc.stdout
    assert "fakirplane.helpers" in proc.stdout + proc.stderr


# The Python files whose texts, messages and reading of files the rules below hold.
def python_sources(package: bool = True) -> list[Path]:
    """The scripts' and benchmarks' files, and the package's (``package``)."""
    return [
        *((REPO / "src").rglob("*.py") if package else ()),
        *(REPO / "workflow/scripts").glob("*.py"),
        *(REPO / "benchmarks").glob("*.py"),
    ]


def matching_lines(pattern: re.Pattern, sources: list[Path]) -> list[str]:
    """path:line of every match of ``pattern`` in the sources' text."""
    return [
        f"{path.relative_to(REPO)}:{source[: m.start()].count(chr(10)) + 1}"
        for path in sources
        for source in [path.read_text(encoding="utf-8")]
        for m in pattern.finditer(source)
    ]


# A plural made by hand in an f-string: "plane{'s' if n != 1 else ''}", "{'' if n == 1 else 's'}".
HAND_MADE_PLURAL = re.compile(r"""\{\s*(['"])s?\1\s+if\b[^{}]*\belse\s+(['"])s?\2\s*\}""")


def test_no_module_writes_a_plural_by_hand():
    # every count of the package's texts, messages and announcements goes through words.plural
    # (or words.noun_for), so that "1 plane" and "2 planes" have one home
    assert HAND_MADE_PLURAL.search("f\"{n} plane{'' if n == 1 else 's'}\"")
    assert HAND_MADE_PLURAL.search('f\'{n} core{"s" if n > 1 else ""}\'')
    sources = python_sources()
    found = matching_lines(HAND_MADE_PLURAL, sources)
    assert len(sources) > 100 and not found, found


# A plural hedged in a text: "3 run(s)", "missing column(s)" (a count's noun is the count
# rule's, words.plural or words.noun_for). Only string literals are searched: code such as
# np.isfinite(s) is no text.
HEDGED_PLURAL = re.compile(r"[A-Za-z]\(s\)")
# From Python 3.12 an f-string is tokens of its own, its text between the braces FSTRING_MIDDLE.
TEXT_TOKENS = {tokenize.STRING} | {getattr(tokenize, "FSTRING_MIDDLE", tokenize.STRING)}


def hedged_plurals(sources: list[Path], root: Path = REPO) -> list[str]:
    """path:line (from ``root``) of every string literal, f-strings' text included, that hedges
    a plural."""
    found = []
    for path in sources:
        with tokenize.open(path) as handle:
            for token in tokenize.generate_tokens(handle.readline):
                if token.type in TEXT_TOKENS and HEDGED_PLURAL.search(token.string):
                    found.append(f"{path.relative_to(root)}:{token.start[0]}")
    return found


def test_no_text_hedges_a_plural(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text(
        'ok = np.isfinite(s)\nunit = "time per dataset (s)"\nbad = f"only {n} run(s): too few"\n',
        encoding="utf-8",
    )
    assert hedged_plurals([sample], tmp_path) == ["sample.py:3"]
    sources = python_sources()
    found = hedged_plurals(sources)
    assert len(sources) > 100 and not found, found


# YAML is read by resources.safe_load (libyaml where it is built, a plain str for Snakemake's
# AnnotatedString): the scripts and benchmarks read it as the package does.
DIRECT_YAML_LOAD = re.compile(r"\byaml\.(safe_load|load|full_load|unsafe_load)\(")


def test_scripts_and_benchmarks_read_yaml_with_the_package_loader():
    sources = python_sources(package=False)
    found = matching_lines(DIRECT_YAML_LOAD, sources)
    assert len(sources) > 20 and not found, found


# What a reader takes in at once: a module of at most 600 lines, a function of at most 100.
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100


def oversized(sources: list[Path], root: Path = REPO) -> list[str]:
    """Every module over MAX_MODULE_LINES and every function over MAX_FUNCTION_LINES (its
    decorators, signature and body), as path[:line name] (n lines)."""
    import ast

    found = []
    for path in sources:
        text = path.read_text(encoding="utf-8")
        name = path.relative_to(root)
        if text.count("\n") > MAX_MODULE_LINES:
            found.append(f"{name} ({text.count(chr(10))} lines)")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                length = node.end_lineno - first + 1
                if length > MAX_FUNCTION_LINES:
                    found.append(f"{name}:{node.lineno} {node.name} ({length} lines)")
    return found


def test_no_module_or_function_is_longer_than_a_reader_takes_in(tmp_path):
    sample = tmp_path / "sample.py"
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    sample.write_text(f"def short():\n    pass\n\n\ndef long():\n{body}", encoding="utf-8")
    assert oversized([sample], tmp_path) == [f"sample.py:5 long ({MAX_FUNCTION_LINES + 1} lines)"]
    sample.write_text("x = 1\n" * (MAX_MODULE_LINES + 1), encoding="utf-8")
    assert oversized([sample], tmp_path) == [f"sample.py ({MAX_MODULE_LINES + 1} lines)"]
    sources = python_sources()
    found = oversized(sources)
    assert len(sources) > 100 and not found, found
