"""Building the manuscript PDF: latexmk with reproducible bytes, TeX detection, install hint.

Also the list of the files the manuscript reads.

Layout::

    manuscript/manuscript.tex          the template, wherever the workflow lives (a clone, a
                                       module, Snakemake's copy of a github() module)
    results/tex/<TEX_INPUTS>           tables and macros, ``\\input{<name>}``
    results/figures/<FIGURE_FILES>     figures, ``\\includegraphics{<name>}``
    results/manuscript/manuscript.pdf  the built report (auxiliary files go to another folder)

The template names its generated inputs by file name only; the build finds them in the run's
``results/`` through ``TEXINPUTS``, so the template compiles from wherever it is, against the
results of any working directory.  The build never enables shell escape, fixes
the date and strips the PDF's time stamps and trailer id, so identical inputs give identical bytes.

Everything here is pure except :func:`build_pdf`, which runs the compiler.  Light on purpose (no
pandas or jinja2): the workflow reads :data:`TEX_TABLES` while it builds its job graph.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections.abc import Iterable
from pathlib import Path

from .figures import paper_figures

__all__ = [
    "MANUSCRIPT_TEX",
    "MANUSCRIPT_PDF",
    "TEX_DIR",
    "FIGURES_DIR",
    "TEX_INPUTS",
    "TEX_TABLES",
    "FIGURE_FILES",
    "TEX_PACKAGES",
    "INSTALL_HINT",
    "TEX_FIX",
    "TexNotFound",
    "LatexError",
    "tex_available",
    "missing_inputs",
    "latex_errors",
    "input_dirs",
    "input_path",
    "build_env",
    "latexmk_command",
    "build_pdf",
]

MANUSCRIPT_TEX = "manuscript/manuscript.tex"
MANUSCRIPT_PDF = "results/manuscript/manuscript.pdf"
TEX_DIR = "results/tex"
FIGURES_DIR = "results/figures"

# The one list of the files the report \input's from results/tex/ (the tables rule makes
# them, workflow/scripts/tables.py renders each: the macros by report.macros, the tables by
# report.tex_tables).
TEX_TABLES = (
    "macros",
    "fits_table",
    "validation_table",
    "model_comparison_table",
    "datasets_table",
    "estimators_table",
    "plane_coverage_table",
)
TEX_INPUTS = tuple(f"{name}.tex" for name in TEX_TABLES)

# The figures the report includes from results/figures/ (the paper's numbering).
FIGURE_FILES = tuple(f"{name}.pdf" for name in paper_figures())

# The Debian/Ubuntu packages that give latexmk, pdflatex and the fonts and packages the report
# uses (the list .ci/run installs).
TEX_PACKAGES = (
    "latexmk",
    "texlive-latex-base",
    "texlive-latex-recommended",
    "texlive-latex-extra",
    "texlive-fonts-recommended",
)
INSTALL_HINT = (
    "no TeX engine found (latexmk and pdflatex), so the manuscript PDF is not built; "
    "to build it install: apt-get install " + " ".join(TEX_PACKAGES)
)
# What a user without TeX can do instead (every other result is built by then).
TEX_FIX = (
    "install TeX as above and run the same command again, or leave the manuscript out: "
    "--config manuscript=false (manuscript: false in the config)"
)

# A fixed date for everything TeX stamps (1970-01-01); the report itself prints no date.
SOURCE_DATE_EPOCH = "0"


class LatexError(RuntimeError):
    """The compiler failed; the message quotes the first errors of the log and names the log."""


class TexNotFound(LatexError):
    """No TeX engine on this machine; the message is :data:`INSTALL_HINT`."""


def tex_available() -> bool:
    """True when latexmk and pdflatex are both on PATH."""
    return shutil.which("latexmk") is not None and shutil.which("pdflatex") is not None


def missing_inputs(root: str | Path = ".") -> list[str]:
    """The tables, macros and figures the report needs that are absent under ``root``."""
    root = Path(root)
    wanted = [f"{TEX_DIR}/{name}" for name in TEX_INPUTS]
    wanted += [f"{FIGURES_DIR}/{name}" for name in FIGURE_FILES]
    return [rel for rel in wanted if not (root / rel).is_file()]


_ERROR_LINE = re.compile(r"^(!.*|[^\s:]+\.(tex|sty|cls|def):\d+: .*)$")


def latex_errors(log_text: str, limit: int = 5) -> list[str]:
    """The first error messages of a TeX log, each with the ``l.<n>`` context line after it."""
    lines = log_text.splitlines()
    found: list[str] = []
    for i, line in enumerate(lines):
        if _ERROR_LINE.match(line):
            context = next((lines[j] for j in range(i + 1, min(i + 12, len(lines)))
                            if lines[j].startswith("l.")), "")  # fmt: skip
            found.append(f"{line.strip()} {context.strip()}".strip())
            if len(found) >= limit:
                break
    return found


def input_dirs(root: str | Path = ".") -> list[Path]:
    """The folders of the generated inputs under a working directory (results/tex, figures)."""
    return [Path(root) / TEX_DIR, Path(root) / FIGURES_DIR]


def input_path(folders: Iterable[str | Path]) -> str:
    """TEXINPUTS that searches these folders first, then TeX's own files (the empty last entry
    stands for TeX's default path)."""
    return os.pathsep.join([*(str(Path(f).resolve()) for f in folders), ""])


def build_env(
    base: dict[str, str] | None = None, inputs: Iterable[str | Path] | None = None
) -> dict[str, str]:
    """The compiler's environment: fixed date, shell escape forced off whatever texmf.cnf says,
    and (given ``inputs``) the folders of the generated inputs on TeX's search path."""
    env = dict(os.environ if base is None else base)
    env.update(
        SOURCE_DATE_EPOCH=SOURCE_DATE_EPOCH,
        FORCE_SOURCE_DATE="1",
        shell_escape="f",  # texmf.cnf variable; overrides a site that enables it
        TZ="UTC",
    )
    if inputs is not None:
        env["TEXINPUTS"] = input_path(inputs)
    return env


def latexmk_command(tex_path: Path, outdir: Path) -> list[str]:
    """latexmk in pdflatex mode, non-interactive, stopping at the first error, no shell escape."""
    pdflatex = (
        "pdflatex -no-shell-escape -interaction=nonstopmode -halt-on-error -file-line-error %O %S"
    )
    return [
        "latexmk",
        "-norc",  # no user or site rc file may change the engine or its options
        "-pdf",
        f"-pdflatex={pdflatex}",
        "-cd",
        f"-outdir={outdir}",
        "-interaction=nonstopmode",
        "-halt-on-error",
        "-file-line-error",
        str(tex_path),
    ]


def build_pdf(
    tex_path: str | Path,
    out_pdf: str | Path,
    workdir: str | Path,
    inputs: Iterable[str | Path],
    timeout_s: float = 600.0,
) -> Path:
    """Compile ``tex_path`` into ``out_pdf``, finding the generated tables and figures in the
    folders ``inputs`` (see :func:`input_dirs`); auxiliary files go to ``workdir``.

    Returns the path of the TeX log.  Raises :class:`TexNotFound` when TeX is absent (with
    :data:`INSTALL_HINT`) or the compile fails (quoting the log's first errors).
    """
    if not tex_available():
        raise TexNotFound(INSTALL_HINT)
    tex_path = Path(tex_path).resolve()
    if not tex_path.is_file():
        raise LatexError(f"{tex_path}: no such file")
    workdir = Path(workdir).resolve()
    workdir.mkdir(parents=True, exist_ok=True)
    log_path = workdir / (tex_path.stem + ".log")
    built = workdir / (tex_path.stem + ".pdf")
    try:
        proc = subprocess.run(
            latexmk_command(tex_path, workdir),
            cwd=tex_path.parent,
            env=build_env(inputs=inputs),
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    except subprocess.TimeoutExpired as exc:
        raise LatexError(f"{tex_path.name}: latexmk did not finish in {timeout_s:.0f} s") from exc
    if proc.returncode != 0 or not built.is_file():
        log_text = log_path.read_text(errors="replace") if log_path.is_file() else ""
        errors = latex_errors(log_text) or (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        raise LatexError(
            f"{tex_path.name} did not compile (latexmk exit {proc.returncode}); "
            f"full log: {log_path}\n" + "\n".join(f"  {e}" for e in errors)
        )
    out_pdf = Path(out_pdf)
    out_pdf.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(built, out_pdf)
    return log_path
