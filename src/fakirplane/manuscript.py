"""Build the reproduction report with latexmk/pdflatex, and the list of what the report reads.

Layout (relative to the repository root)::

    manuscript/manuscript.tex     the report; ``latexmk -cd`` compiles it inside manuscript/
    results/tex/<TEX_INPUTS>      tables and macros, read as ``\\input{../results/tex/...}``
    results/figures/<FIGURES>     figures, found through ``\\graphicspath{{../results/figures/}}``
    results/manuscript/manuscript.pdf   the built report (auxiliary files go to a separate folder)

So the report builds from any checkout whose ``results/`` sits beside ``manuscript/``, and a copy of
both folders (as the tests make) builds the same way.  The build never enables shell escape, fixes
the date and strips the PDF's time stamps and trailer id, so identical inputs give identical bytes.

Everything here is pure except :func:`build_pdf`, which runs the compiler.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

__all__ = [
    "MANUSCRIPT_TEX",
    "MANUSCRIPT_PDF",
    "TEX_DIR",
    "FIGURES_DIR",
    "TEX_INPUTS",
    "FIGURES",
    "MACROS",
    "INSTALL_HINT",
    "LatexError",
    "tex_available",
    "missing_inputs",
    "latex_errors",
    "build_env",
    "latexmk_command",
    "build_pdf",
]

MANUSCRIPT_TEX = "manuscript/manuscript.tex"
MANUSCRIPT_PDF = "results/manuscript/manuscript.pdf"
TEX_DIR = "results/tex"
FIGURES_DIR = "results/figures"

# The files the report \input's from results/tex/, with the function that renders each.
TEX_INPUTS = {
    "macros.tex": "tables.render_macros(values, required=MACROS)",
    "fits_table.tex": "tables.render_fits_table(results/tables/fits.csv)",
    "validation_table.tex": "tables.render_validation_table(results/validation.csv)",
    "model_comparison_table.tex": "tables.render_model_comparison_table(model_comparison.csv)",
    "datasets_table.tex": "tables.render_datasets_table(loaded datasets)",
}

# The figures the report includes from results/figures/.
FIGURES = {
    "fig1.pdf": "set-up and nail lattice schematic",
    "fig2.pdf": "h/d_g vs theta without nails, d_g = 0.33, 0.75, 1.2 mm, with fits",
    "fig3.pdf": "(a) tan theta1 and tan theta2, (b) lambda vs d_g, with lambda = d_g",
    "fig4.pdf": "(a) start and (b) stop curves for d_g = 0.75 mm on the three planes",
    "fig5.pdf": "Delta tan theta1 vs d_g with the per-spacing fits",
    "fig6.pdf": "Delta tan theta1 vs D d_g / Delta^2 with the collapse fit",
    "fig7.pdf": "critical thickness h_c/d_g vs Delta^2/(D d_g) with the eq. (6) prediction",
    "fig8.pdf": "forest scenario: h(theta) with and without the forest (start and stop)",
}

# Every number the text uses, as keys of the dict given to tables.render_macros; the macro is
# tables.macro_name(key) (collapse_slope -> \CollapseSlope).  Values: see render_macros.
MACROS = {
    # data
    "software_version": "fakirplane version that produced the results (str)",
    "n_datasets": "number of datasets analysed (int)",
    "n_grain_sizes": "number of distinct grain diameters (int)",
    "grain_min_mm": "smallest grain diameter, mm",
    "grain_max_mm": "largest grain diameter, mm",
    "n_runs": "total number of runs over all datasets (int)",
    "n_points": "total number of (h, theta) points, start and stop (int)",
    "uncertainty_method": "method behind the confidence intervals, e.g. covariance (str)",
    # planes without nails
    "tan_theta1_min": "smallest tan(theta1) over the fits without nails",
    "tan_theta1_max": "largest tan(theta1) over the fits without nails",
    "tan_theta2_min": "smallest tan(theta2) over the fits without nails",
    "tan_theta2_max": "largest tan(theta2) over the fits without nails",
    "theta1_start_minus_stop_deg": "mean theta1(start) - theta1(stop) over grain sizes, deg",
    "theta2_start_minus_stop_deg": "mean theta2(start) - theta2(stop) over grain sizes, deg",
    "lambda_over_dg_mean": "mean lambda/d_g over the fits without nails",
    # planes with nails and the collapse
    "collapse_slope": "slope of Delta tan theta1 against D d_g/Delta^2 (fig. 6)",
    "collapse_slope_ci_lo": "lower 95% bound of collapse_slope",
    "collapse_slope_ci_hi": "upper 95% bound of collapse_slope",
    "published_collapse_slope": "the paper's collapse slope (5.5)",
    "spacing_wide_mm": "the larger nail spacing, mm (paper: 10 sqrt 2)",
    "slope_wide_per_mm": "slope of Delta tan theta1 against d_g at the larger spacing, 1/mm",
    "slope_wide_ci_lo": "lower 95% bound of slope_wide_per_mm",
    "slope_wide_ci_hi": "upper 95% bound of slope_wide_per_mm",
    "published_slope_wide_per_mm": "the paper's slope at the larger spacing (0.07)",
    "spacing_dense_mm": "the smaller nail spacing, mm (paper: 5 sqrt 2)",
    "slope_dense_per_mm": "slope of Delta tan theta1 against d_g at the smaller spacing, 1/mm",
    "slope_dense_ci_lo": "lower 95% bound of slope_dense_per_mm",
    "slope_dense_ci_hi": "upper 95% bound of slope_dense_per_mm",
    "published_slope_dense_per_mm": "the paper's slope at the smaller spacing (0.22)",
    "alpha": "drag coefficient alpha used for h_s (Albert et al.: 5)",
    "alpha_sd": "its standard uncertainty (1)",
    "hs_over_dg": "h_s/d_g = collapse_slope / alpha",
    "hs_over_dg_ci_lo": "lower 95% bound of hs_over_dg",
    "hs_over_dg_ci_hi": "upper 95% bound of hs_over_dg",
    # what the reproduction adds
    "n_validated": "number of published values checked (int)",
    "n_validated_pass": "how many of them are within tolerance (int)",
    "n_model_comparisons": "number of (dataset, curve) pairs compared (int)",
    "n_prefer_hyperbolic": "pairs where the 1/(1+h/lambda) law is preferred (int)",
    "n_prefer_exponential": "pairs where the exp(-h/lambda) law is preferred (int)",
    "joint_slope": "collapse slope from the joint fit of all points",
    "joint_slope_ci_lo": "lower 95% bound of joint_slope",
    "joint_slope_ci_hi": "upper 95% bound of joint_slope",
    "joint_rmse_ratio": "RMSE(joint) / RMSE(two-stage) of the slope over bench replicates",
    "beta": "exponent of Delta tan theta1 = k (D d_g/Delta^2)^beta",
    "beta_ci_lo": "lower 95% bound of beta",
    "beta_ci_hi": "upper 95% bound of beta",
    "hc_over_dg_min": "smallest h_c/d_g of eq. (6) over (d_g, Delta, curve)",
    "hc_over_dg_max": "largest h_c/d_g of eq. (6) over (d_g, Delta, curve)",
    # one forest scenario (start curve)
    "forest_scenario": "name of the scenario shown (str)",
    "forest_obstacle_diameter_mm": "trunk diameter D, mm",
    "forest_spacing_mm": "trunk spacing Delta, mm",
    "forest_grain_diameter_mm": "grain (rock) size d_g, mm",
    "forest_theta1_deg": "theta1 with the forest, start curve, deg",
    "forest_delta_theta1_deg": "shift of theta1 by the forest, start curve, deg",
    "forest_delta_theta1_ci_lo": "lower 95% bound of forest_delta_theta1_deg",
    "forest_delta_theta1_ci_hi": "upper 95% bound of forest_delta_theta1_deg",
    "forest_h_c_mm": "critical thickness h_c of eq. (6), start curve, mm",
    "forest_caveat": "the calculator's warning on extrapolation, in words (str)",
}

INSTALL_HINT = (
    "no TeX engine found, so the PDF was not built; to build it install: "
    "apt-get install latexmk texlive-latex-base texlive-latex-recommended texlive-latex-extra "
    "texlive-fonts-recommended"
)

# A fixed date for everything TeX stamps (1970-01-01); the report itself prints no date.
SOURCE_DATE_EPOCH = "0"


class LatexError(RuntimeError):
    """The compiler failed; the message quotes the first errors of the log and names the log."""


def tex_available() -> bool:
    """True when latexmk and pdflatex are both on PATH."""
    return shutil.which("latexmk") is not None and shutil.which("pdflatex") is not None


def missing_inputs(root: str | Path = ".") -> list[str]:
    """The tables, macros and figures the report needs that are absent under ``root``."""
    root = Path(root)
    wanted = [f"{TEX_DIR}/{name}" for name in TEX_INPUTS] + [f"{FIGURES_DIR}/{n}" for n in FIGURES]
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


def build_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """The compiler's environment: fixed date, shell escape forced off whatever texmf.cnf says."""
    env = dict(os.environ if base is None else base)
    env.update(
        SOURCE_DATE_EPOCH=SOURCE_DATE_EPOCH,
        FORCE_SOURCE_DATE="1",
        shell_escape="f",  # texmf.cnf variable; overrides a site that enables it
        TZ="UTC",
    )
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
    timeout_s: float = 600.0,
) -> Path:
    """Compile ``tex_path`` into ``out_pdf``; auxiliary files go to ``workdir``.

    Returns the path of the TeX log.  Raises :class:`LatexError` when TeX is absent (with
    :data:`INSTALL_HINT`) or the compile fails (quoting the log's first errors).
    """
    if not tex_available():
        raise LatexError(INSTALL_HINT)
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
            env=build_env(),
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
