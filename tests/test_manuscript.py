"""The report's build: its inputs, the compiler call, and a full compile on stand-in results."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fakirplane.report import macros, manuscript, tex_tables

REPO = Path(__file__).resolve().parents[1]
TEX = REPO / manuscript.MANUSCRIPT_TEX

needs_tex = pytest.mark.skipif(
    not manuscript.tex_available() or shutil.which("pdftotext") is None,
    reason=f"{manuscript.INSTALL_HINT}, and poppler-utils (pdftotext) for the tests",
)


# ---------------------------------------------------------------------------------------------
# stand-in results
# ---------------------------------------------------------------------------------------------


def placeholder_pdf(label: str, width_pt: int = 244, height_pt: int = 160) -> bytes:
    """A one-page vector PDF with a frame and a label; byte-stable, no dependencies."""
    stream = (
        f"0.5 w 2 2 {width_pt - 4} {height_pt - 4} re S "
        f"BT /F1 12 Tf 20 {height_pt // 2} Td ({label}) Tj ET"
    ).encode()
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {width_pt} {height_pt}] "
        f"/Resources << /Font << /F1 5 0 R >> >> /Contents 4 0 R >>".encode(),
        b"<< /Length %d >>\nstream\n" % len(stream) + stream + b"\nendstream",
        b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>",
    ]
    out = bytearray(b"%PDF-1.4\n")
    offsets = []
    for i, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += b"%d 0 obj\n" % i + body + b"\nendobj\n"
    xref = len(out)
    out += b"xref\n0 %d\n0000000000 65535 f \n" % (len(objects) + 1)
    out += b"".join(b"%010d 00000 n \n" % off for off in offsets)
    out += b"trailer\n<< /Size %d /Root 1 0 R >>\nstartxref\n%d\n%%%%EOF\n" % (
        len(objects) + 1,
        xref,
    )
    return bytes(out)


def dummy_macros() -> dict:
    """A value of the right kind for every macro the report uses."""
    values: dict = {}
    for i, (key, macro) in enumerate(macros.MACROS.items()):
        if key.endswith("_with_noun"):  # a count and its noun, as words.plural writes them
            values[key] = f"{10 + i} items"
        elif macro.format == macros.TEXT:
            values[key] = f"{key} text with 50% of_specials & more."
        elif macro.format == macros.INTEGER:
            values[key] = 10 + i
        else:
            values[key] = 0.1 * i - 1.0
    values["forest_caveat"] = r"outside the measured range; see \input{/etc/passwd}."
    return values


def fits_frame() -> pd.DataFrame:
    rows = []
    for dg in (0.33, 0.75, 1.2):
        for spacing in (np.nan, 14.14, 7.07):
            for curve in ("start", "stop"):
                fakir = not np.isnan(spacing)
                rows.append(
                    {
                        "dataset": f"glass_{dg}_{'bare' if not fakir else f'D2_S{spacing}'}",
                        "curve": curve,
                        "grain_diameter_mm": dg,
                        "nail_diameter_mm": 2.0 if fakir else np.nan,
                        "nail_spacing_mm": spacing,
                        "theta1_deg": 25.4,
                        "theta1_lo_deg": 25.1,
                        "theta1_hi_deg": 25.7,
                        "theta2_deg": 46.9,
                        "theta2_lo_deg": np.nan if fakir else 45.2,
                        "theta2_hi_deg": np.nan if fakir else 48.1,
                        "lambda_mm": 0.71,
                        "lambda_lo_mm": np.nan if fakir else 0.65,
                        "lambda_hi_mm": np.nan if fakir else 0.77,
                        "fixed": "theta2_deg;lambda_mm" if fakir else "",
                        "identified": True,
                        "n_points": 60,
                    }
                )
    rows[0].update(
        theta2_deg=np.nan,
        theta2_lo_deg=np.nan,
        theta2_hi_deg=np.nan,
        identified=False,
        reasons="theta2 lies far beyond the steepest angle",
    )
    return pd.DataFrame(rows)


def write_dummy_results(root: Path) -> None:
    """results/tex and results/figures as the workflow would write them, with stand-in values."""
    tex_dir = root / manuscript.TEX_DIR
    fig_dir = root / manuscript.FIGURES_DIR
    tex_dir.mkdir(parents=True)
    fig_dir.mkdir(parents=True)
    # The last row is as wide as the bundled table's widest cells (its quantity and source).
    validation = pd.DataFrame(
        {
            "quantity": ["theta1 start, d_g = 0.75 mm", "collapse slope",
                         "theta1_start_dg0.75_spacing14"],
            "source": ["Fig. 2", "Fig. 6", "Section Modelling"],
            "unit": ["deg", "", "deg"],
            "published": [25.4, 5.5, 26.7],
            "reproduced": [25.43, 5.61, 26.61],
            "ci_lo": [25.1, 5.2, 26.44],
            "ci_hi": [25.8, 6.0, 26.79],
            "tolerance": [0.5, 0.3, 0.7],
            "pass": [True, True, True],
            "paper_method": [25.47, 5.51, 26.77],
            "paper_method_pass": [True, True, True],
        }
    )  # fmt: skip
    comparison = pd.DataFrame(
        [
            {"dataset": "glass_0.75_bare", "curve": c, "law": law, "aic": a, "bic": a + 3.0,
             "preferred": law == "hyperbolic"}
            for c in ("start", "stop")
            for law, a in (("hyperbolic", -210.2), ("exponential", -190.7))
        ]
    )  # fmt: skip
    datasets = [
        {
            "dataset": "glass_0.75_bare",
            "grain_diameter_mm": 0.75,
            "nail_diameter_mm": None,
            "nail_spacing_mm": None,
            "synthetic": True,
            "material": "glass beads",
            "description": r"virtual bench \write18{touch pwned} \catcode`\@=11 #1 ~$x^2$",
            "sha256": {"dataset.yaml": "a" * 64, "avalanches.csv": "0123456789abcdef" * 4},
        }
    ]
    files = {
        "macros.tex": macros.render_macros(dummy_macros()),
        "fits_table.tex": tex_tables.render_fits_table(fits_frame()),
        "validation_table.tex": tex_tables.render_validation_table(validation),
        "model_comparison_table.tex": tex_tables.render_model_comparison_table(comparison),
        "datasets_table.tex": tex_tables.render_datasets_table(datasets),
        "estimators_table.tex": tex_tables.render_estimators_table(study_rows()),
        "plane_coverage_table.tex": tex_tables.render_plane_coverage_table(study_rows()),
    }
    assert set(files) == set(manuscript.TEX_INPUTS)
    for name, text in files.items():
        (tex_dir / name).write_text(text, encoding="utf-8")
    for name in manuscript.FIGURE_FILES:
        (fig_dir / name).write_bytes(placeholder_pdf(f"placeholder {Path(name).stem}"))


def study_rows() -> list[dict]:
    """Stand-in rows of the committed estimator study (results/benchmarks/...)."""
    base = {
        "design": "small_shared", "estimator": "likelihood", "setting": "correlated/hksj",
        "curve": "", "reported": "True", "bias": "0.01", "bias_se": "0.02", "rmse": "0.37",
        "coverage95": "0.93", "coverage95_lo": "0.885", "coverage95_hi": "0.961",
        "sd_over_spread": "1.01", "seconds_per_replicate": "2.4",
    }  # fmt: skip
    rows = [{**base, "parameter": "collapse_slope"}]
    rows += [
        {**base, "parameter": p, "curve": c}
        for p in ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_fakir_deg")
        for c in ("start", "stop")
    ]
    return rows


def repo_copy(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    (root / "manuscript").mkdir(parents=True)
    shutil.copy(TEX, root / manuscript.MANUSCRIPT_TEX)
    write_dummy_results(root)
    return root


# ---------------------------------------------------------------------------------------------
# pure parts
# ---------------------------------------------------------------------------------------------


def test_every_declared_macro_is_used_by_the_report_and_has_a_valid_name():
    text = TEX.read_text()
    unused = [m.key for m in macros.MACROS.values() if "\\" + m.name not in text]
    assert unused == []


def test_report_reads_exactly_the_declared_inputs_and_figures():
    text = TEX.read_text()
    inputs = re.findall(r"\\input\{([^}]+)\}", text)
    figures = re.findall(r"\\includegraphics(?:\[[^]]*\])?\{([^}]+)\}", text)
    assert sorted(inputs) == sorted(manuscript.TEX_INPUTS)
    assert sorted(f + ".pdf" for f in figures) == sorted(manuscript.FIGURE_FILES)
    # Named without a folder: found through TEXINPUTS wherever the template lives.
    assert "../results" not in text and "\\graphicspath" not in text


def test_report_keeps_reproducible_pdf_settings_and_no_shell_escape():
    text = TEX.read_text()
    for setting in ("\\pdfinfoomitdate=1", "\\pdftrailerid{}", "\\pdfsuppressptexinfo=-1"):
        assert setting in text
    assert "shell-escape" not in text and "write18" not in text


def test_compiler_command_and_environment_disable_shell_escape_and_fix_the_date(tmp_path):
    cmd = manuscript.latexmk_command(Path("m.tex"), tmp_path)
    assert cmd[0] == "latexmk" and "-pdf" in cmd and "-cd" in cmd and "-norc" in cmd
    assert "-halt-on-error" in cmd and "-interaction=nonstopmode" in cmd
    engine = next(c for c in cmd if c.startswith("-pdflatex="))
    assert "-no-shell-escape" in engine and "-shell-escape" not in engine.replace("-no-shell", "")
    env = manuscript.build_env({"PATH": "/usr/bin", "shell_escape": "t"})
    assert env["SOURCE_DATE_EPOCH"] == "0" and env["FORCE_SOURCE_DATE"] == "1"
    assert env["shell_escape"] == "f" and env["PATH"] == "/usr/bin"


def test_latex_errors_quotes_the_error_and_its_line():
    log = (
        "junk\n./manuscript.tex:12: Undefined control sequence.\nl.12 \\Foo\n"
        "  \n! Emergency stop.\n"
    )
    errors = manuscript.latex_errors(log)
    assert errors[0] == "./manuscript.tex:12: Undefined control sequence. l.12 \\Foo"
    assert errors[1] == "! Emergency stop."


def test_missing_inputs_lists_what_is_absent(tmp_path):
    assert len(manuscript.missing_inputs(tmp_path)) == len(manuscript.TEX_INPUTS) + len(
        manuscript.FIGURE_FILES
    )
    write_dummy_results(tmp_path)
    assert manuscript.missing_inputs(tmp_path) == []
    (tmp_path / manuscript.FIGURES_DIR / "fig3.pdf").unlink()
    assert manuscript.missing_inputs(tmp_path) == ["results/figures/fig3.pdf"]


def test_build_without_tex_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setattr(manuscript.shutil, "which", lambda name: None)
    assert manuscript.tex_available() is False
    with pytest.raises(manuscript.TexNotFound, match="apt-get install latexmk"):
        manuscript.build_pdf(TEX, tmp_path / "out.pdf", tmp_path / "build", [tmp_path])
    assert "\n" not in manuscript.INSTALL_HINT


# ---------------------------------------------------------------------------------------------
# real compiles
# ---------------------------------------------------------------------------------------------


@needs_tex
def test_full_report_compiles_with_all_figures_and_identical_bytes_twice(tmp_path):
    root = repo_copy(tmp_path)
    tex = root / manuscript.MANUSCRIPT_TEX
    pdf_a = root / "results/manuscript/manuscript.pdf"
    log = manuscript.build_pdf(tex, pdf_a, tmp_path / "build_a", manuscript.input_dirs(root))
    assert log.is_file() and pdf_a.read_bytes().startswith(b"%PDF")
    log_text = log.read_text(errors="replace")
    assert "undefined" not in log_text.lower().replace("undefined references", "")
    assert "Overfull \\hbox" not in log_text, overfull_boxes(log_text)
    # Nothing is written beside the sources: auxiliary files go to the build folder.
    assert sorted(p.name for p in (root / "manuscript").iterdir()) == ["manuscript.tex"]

    # The template in one place and the results in another (a module's template against a
    # project's results, or CI's fresh clone) give the same bytes.
    template = tmp_path / "elsewhere" / "workflow" / "manuscript.tex"
    template.parent.mkdir(parents=True)
    shutil.copy(tex, template)
    other = tmp_path / "elsewhere" / "project"
    shutil.copytree(root / manuscript.TEX_DIR, other / manuscript.TEX_DIR)
    shutil.copytree(root / manuscript.FIGURES_DIR, other / manuscript.FIGURES_DIR)
    pdf_b = tmp_path / "second.pdf"
    manuscript.build_pdf(template, pdf_b, tmp_path / "build_b", manuscript.input_dirs(other))
    assert pdf_a.read_bytes() == pdf_b.read_bytes()
    assert sorted(p.name for p in template.parent.iterdir()) == ["manuscript.tex"]
    assert b"/CreationDate" not in pdf_a.read_bytes() and b"/ID" not in pdf_a.read_bytes()

    text = subprocess.run(
        ["pdftotext", "-layout", str(pdf_a), "-"], capture_output=True, text=True, check=True
    ).stdout
    for name in manuscript.FIGURE_FILES:
        assert f"placeholder {Path(name).stem}" in text
    assert "synthetic" in text
    # Data strings print literally instead of being executed.
    assert r"\write18{touch pwned}" in text and r"\catcode`\@=11 #1 ~$x^2$" in text
    assert r"\input{/etc/passwd}" in text
    assert not (root / "manuscript" / "pwned").exists() and not (tmp_path / "pwned").exists()
    assert "n.i." in text  # the unidentified theta2 of the stand-in fits

    # Only embedded vector fonts: a bitmap (Type 3) font means a missing Type 1 font package.
    fonts = subprocess.run(
        ["pdffonts", str(pdf_a)], capture_output=True, text=True, check=True
    ).stdout.splitlines()[2:]
    report_fonts = [f for f in fonts if "Helvetica" not in f]  # the placeholders' own font
    assert report_fonts and all("Type 1" in f and " yes " in f for f in report_fonts), fonts


def overfull_boxes(log_text: str) -> list[str]:
    """The TeX log's overfull-box warnings, each with the line after it (what overflows)."""
    lines = log_text.splitlines()
    return [" ".join(lines[i : i + 2]) for i, x in enumerate(lines) if x.startswith("Overfull")]


@needs_tex
def test_the_built_manuscript_has_no_overfull_box(built_repo):
    """The manuscript of the bundled results (a table that runs into the margin is an overfull
    box in the TeX log: the validation table was one, 38 pt wide, four times)."""
    log = built_repo / "logs/manuscript_build/manuscript.log"
    log_text = log.read_text(errors="replace")
    assert "Output written on" in log_text
    assert overfull_boxes(log_text) == []


@needs_tex
def test_failed_compile_raises_with_the_tex_error(tmp_path):
    root = repo_copy(tmp_path)
    macros = root / manuscript.TEX_DIR / "macros.tex"
    macros.write_text(macros.read_text().replace("\\newcommand{\\CollapseSlope}", "%"))
    with pytest.raises(manuscript.LatexError, match="Undefined control sequence"):
        manuscript.build_pdf(
            root / manuscript.MANUSCRIPT_TEX,
            tmp_path / "x.pdf",
            tmp_path / "b",
            manuscript.input_dirs(root),
        )
    assert not (tmp_path / "x.pdf").exists()


def _path_without_tex(bin_dir: Path) -> str:
    """A PATH holding every program of this one but latexmk and pdflatex (symlinks)."""
    import os

    bin_dir.mkdir()
    for folder in os.environ["PATH"].split(os.pathsep):
        if not Path(folder).is_dir():
            continue
        for program in Path(folder).iterdir():
            target = bin_dir / program.name
            if program.name not in ("latexmk", "pdflatex") and not target.exists():
                target.symlink_to(program)
    return str(bin_dir)


@pytest.mark.e2e
def test_without_tex_the_targets_are_the_same_and_the_manuscript_job_says_what_to_do(
    built_repo, tmp_path
):
    """The job graph depends on the config, not on what the machine has installed: without
    TeX the same jobs are planned, everything else is built, and the manuscript job stops with
    the packages to install and the config switch; with that switch off the build succeeds."""
    from conftest import copy_of_build, workflow_env
    from conftest import snakemake as run_snakemake_command
    from test_workflow import planned_jobs

    work = copy_of_build(built_repo, tmp_path / "w")
    pdf = work / "results/manuscript/manuscript.pdf"
    pdf.unlink()
    no_tex = {**workflow_env(work), "PATH": _path_without_tex(tmp_path / "bin")}

    def snakemake(*args, env=None):
        return run_snakemake_command(
            "--cores", "2", *args, cwd=work, env=env or workflow_env(work), timeout=600
        )

    with_tex = snakemake("--dry-run", "--quiet", "rules")
    without = snakemake("--dry-run", "--quiet", "rules", env=no_tex)
    assert with_tex.returncode == 0 and without.returncode == 0, without.stderr[-3000:]
    planned = planned_jobs(with_tex.stdout)
    assert planned_jobs(without.stdout) == planned and planned.get("manuscript") == 1, planned

    proc = snakemake(env=no_tex)
    output = proc.stdout + proc.stderr
    assert proc.returncode != 0, output[-3000:]
    for fragment in (
        "no TeX to build the manuscript",
        "apt-get install latexmk",
        "--config manuscript=false",
    ):
        assert fragment in output, output[-3000:]
    assert "Traceback" not in output, output[-3000:]
    assert not pdf.exists() and not list(pdf.parent.glob(".*"))  # no partial output
    assert (work / "results/provenance.json").is_file()

    off = snakemake("--config", "manuscript=false", env=no_tex)
    assert off.returncode == 0, off.stderr[-3000:]


# ---------------------------------------------------------------------------------------------
# the text of a design that is not the paper's
# ---------------------------------------------------------------------------------------------

# a condition, its else and its end, with the {} or the space that ends a number or a word
_BRANCH = re.compile(
    r"\\ifnum\\([A-Za-z]+)([=<>])(\d+)(?:\{\}| )?|\\else(?![A-Za-z]) ?|\\fi(?![A-Za-z])(?:\{\})?"
)


def resolve_source(template: str, values: dict[str, str]) -> str:
    """The template as TeX reads it for these macro values (name -> rendered value): each
    ``\\ifnum\\Flag=N ... \\else ... \\fi`` resolved, then each macro replaced by its value."""
    out, stack, at = [], [], 0  # stack: (this branch printed, its condition held)
    for match in _BRANCH.finditer(template):
        if all(printed for printed, _ in stack):
            out.append(template[at : match.start()])
        at = match.end()
        if match.group(1):
            flag, op, number = int(values[match.group(1)]), match.group(2), int(match.group(3))
            held = {"=": flag == number, "<": flag < number, ">": flag > number}[op]
            stack.append((held, held))
        elif match.group(0).startswith("\\else"):
            _, held = stack.pop()
            stack.append((not held, held))
        else:
            stack.pop()
    assert not stack, "unbalanced \\ifnum ... \\fi"
    out.append(template[at:])
    text = re.sub(r"(?<!\\)%.*", "", "".join(out))  # comments are not text
    names = sorted(values, key=len, reverse=True)
    pattern = re.compile(r"\\(" + "|".join(map(re.escape, names)) + r")(?![A-Za-z])(\{\})?")
    return pattern.sub(lambda m: values[m.group(1)], text)


def rendered_values(**changes) -> dict[str, str]:
    """Every macro's rendered value for the stand-in results of test_tables, changed."""
    from test_tables import stand_in_results

    results = {**stand_in_results(), **changes}
    values = macros.manuscript_values(**results)
    lines = macros.render_macros(values).splitlines()
    found = [re.match(r"\\newcommand\{\\([A-Za-z]+)\}\{(.*)\}% ", line) for line in lines]
    return {m.group(1): m.group(2) for m in found if m}


def newcomer_context():
    """The figures' context of the newcomer's catalog (its one forest scenario)."""
    from test_figures import entries_of

    from fakirplane.domain import build_catalog
    from fakirplane.report.figures import Context

    config = {"forest": {"scenarios": {"trunks_rocks": {}}}, "figures": {}}
    return Context(config, build_catalog(entries_of({0.6: [None, 10.0]})))


def newcomer_results() -> dict:
    """One grain size that is not the paper's, d_g = 0.6 mm, on the plane without nails and
    one fakir plane at 10 mm, simulated, compared with nothing."""
    from test_tables import fit_row, stand_in_results

    base = stand_in_results()
    fits = pd.DataFrame(
        [
            fit_row(dataset="dg0.6_bottom", grain_diameter_mm=0.6, n_runs=16,
                    residual_sd_deg=0.4),
            fit_row(dataset="dg0.6_bottom", grain_diameter_mm=0.6, curve="stop",
                    theta1_deg=22.0, n_runs=16, residual_sd_deg=0.3),
            fit_row(dataset="dg0.6_D2_S10", grain_diameter_mm=0.6, nail_diameter_mm=2.0,
                    nail_spacing_mm=10.0, theta1_deg=28.0, n_runs=16),
        ]
    )  # fmt: skip
    per_spacing = [{"nail_spacing_mm": 10.0, "slope_per_mm": 0.066, "slope_ci95": [0.06, 0.072]}]
    collapse = {**base["collapse"], "per_spacing": per_spacing, "n_planes": 1,
                "scatter_estimated": False, "tau": 0.0, "tau_ci95": None}  # fmt: skip
    design = {"validation_table": False, "compares_with_paper": False, "validation_file": None,
              "paper_design": False,
              "caption_facts": newcomer_context().caption_facts()}  # fmt: skip
    return {
        "fits": fits,
        "collapse": collapse,
        "validation": pd.DataFrame({"pass": []}),
        "datasets": pd.DataFrame({"grain_diameter_mm": [0.6, 0.6], "synthetic": [True, True]}),
        "settings": {**base["settings"], "design": design},
    }


# Sentences that hold only for the paper's design, or for a comparison with its numbers.
PAPER_ONLY = (
    "published values that the pipeline reproduces",
    "in the original work",
    "as in fig.~2 of the original",
    "the two fakir planes",
    "for the two spacings",
    "On the bundled logs",
    "The bundled logs were generated",
    "Every log bundled",
    "in the paper (lines fitted",
    "published (",
    "0.33, 0.75 and 1.2",
    "denser the forest",
    "last column of table",
    "All points fall on one line",
    "as the paper concluded",
)


def test_the_text_of_a_design_that_is_not_the_papers_claims_only_what_it_supports():
    text = resolve_source(TEX.read_text(), rendered_values(**newcomer_results()))
    flat = re.sub(r"\s+", " ", text)
    for sentence in PAPER_ONLY:
        assert sentence not in flat, sentence
    # the design's own numbers and words
    design = "one grain size on the plane without nails and one fakir plane"
    assert f"a design that is not the paper's: {design}." in flat
    assert "for one grain size, $\\dg=0.60$\\,mm" in flat
    assert "the fakir plane has a spacing of 10.00\\,mm" in flat
    assert "shows one grain size, and fig." in flat
    assert "for $\\dg=0.6$\\,mm. Open symbols" in flat
    assert (
        "for $\\dg=0.6$\\,mm on the plane without nails and on its fakir plane ($\\Delta=10.00$"
        in flat
    )
    assert "for the spacing ($\\Delta=10.00$\\,mm); open symbols" in flat
    # a count and its noun agree (words.plural)
    assert "Of 1 curve, " in flat and "1 curves" not in flat
    assert "0.066\\,mm$^{-1}$ [0.060,\\,0.072] at $\\Delta=10.00$\\,mm" in flat
    assert "The logs analysed here are \\emph{synthetic}: a simulator wrote them." in flat
    assert "fits the collapse of the nail effect" in flat
    # one plane: the slope's interval assumes the planes on the line, wherever it is quoted
    caveat = "unknown (1 plane, fewer than 3)"
    assert flat.count(caveat) >= 4, flat.count(caveat)
    assert "On these logs $s=5.50$ [5.10,\\,5.90] over 1 plane (the scatter" in flat.replace(
        "\\CI{5.10}{5.90}", "[5.10,\\,5.90]"
    )


def test_the_text_of_the_papers_design_keeps_its_comparisons():
    from test_tables import fit_row, stand_in_results

    base = stand_in_results()
    wide = fit_row(dataset="g_0.75_D2_S14", nail_diameter_mm=2.0, nail_spacing_mm=14.14)
    paper = {
        "fits": pd.concat([base["fits"], pd.DataFrame([wide])], ignore_index=True),
        "datasets": base["datasets"].assign(synthetic=True),
    }
    text = re.sub(r"\s+", " ", resolve_source(TEX.read_text(), rendered_values(**paper)))
    for sentence in PAPER_ONLY[:6]:
        assert sentence in text, sentence
    assert "as in fig.~2 of the original, and fig." in text
    assert "gives the last column of table~\\ref{tab:validation}. Figure" in text
    assert "All points fall on one line in that variable (fig." in text
    assert "a flowing depth of about one grain, as the paper concluded." in text
    assert "for $\\dg=0.33$, 0.75 and 1.2\\,mm. Open symbols" in text
    assert "on the two fakir planes ($\\Delta=14.14$ and 7.07\\,mm)" in text
    assert "Of the 3 published values that the pipeline reproduces, 2 lie within" in text
    assert "against 5.5 in the original work, and it adds" in text


# ---------------------------------------------------------------------------------------------
# one home for a caption, one rule for a count and its noun
# ---------------------------------------------------------------------------------------------


def test_the_report_and_the_manuscript_write_each_caption_from_one_function(monkeypatch):
    from fakirplane.report import figures
    from fakirplane.report.captions import Sym, latex, plain_text

    context = newcomer_context()
    facts = context.caption_facts()
    values = rendered_values(**newcomer_results())
    source = TEX.read_text()
    names = figures.shared_captions()
    assert names == [f"fig{n}" for n in range(1, 9)]
    for name in names:
        declared = figures.figure(name).caption
        words = declared(facts) if callable(declared) else declared
        tex_name = macros.MACROS[f"{name}_caption"].name
        assert values[tex_name] == latex(words), name
        assert figures.caption_of(name, context) == f"Fig. {name[3:]}: {plain_text(words)}"
        # the figure environment quotes the macro and has no caption text of its own
        assert f"\\caption{{\\{tex_name}}}" in source, name
    # the same facts in both: d_g = 0.6 mm, its one plane at 10 mm, the collapse of one plane
    assert "for d_g = 0.6 mm on the plane" in figures.caption_of("fig4", context)
    assert "for $\\dg=0.6$\\,mm on the plane" in values["FigFourCaption"]
    for name in ("FigFiveCaption", "FigSixCaption", "FigEightCaption"):
        assert "unknown (1 plane, fewer than 3)" in values[name], name
    # one function: a changed caption function changes both captions
    marked = dataclasses.replace(
        figures.figure("fig5"),
        caption=lambda f: ["marked ", Sym("x", "$x$"), f" {f['spacings_mm']}"],
    )
    real = figures.figure
    monkeypatch.setattr(figures, "figure", lambda name: marked if name == "fig5" else real(name))
    assert figures.caption_of("fig5", context) == "Fig. 5: marked x [10.0]"
    assert rendered_values(**newcomer_results())["FigFiveCaption"] == "marked $x$ [10.0]"


def test_the_static_captions_are_written_once_for_the_report_and_the_manuscript(monkeypatch):
    """Figs. 1, 3 and 7 say the same whatever the data: their words are a declared sequence of
    parts, and both captions change when it does."""
    from fakirplane.report import figures
    from fakirplane.report.captions import Sym

    context = newcomer_context()
    values = rendered_values(**newcomer_results())
    assert figures.caption_of("fig1", context).startswith(
        "Fig. 1: Left: the inclined plane, the layer of thickness h at angle theta, and"
    )
    assert values["FigOneCaption"].startswith(
        "Left: the inclined plane, the layer of thickness $h$ at angle $\\theta$, and"
    )
    # the report's equation numbers are the manuscript's: (1) the law, (7) and (6) for h_c
    assert "Parameters of eq. (1) against" in figures.caption_of("fig3", context)
    assert "Parameters of eq.~(\\ref{eq:law}) against" in values["FigThreeCaption"]
    assert "95\\% intervals. (a)~$\\tan\\tone$ and $\\tan\\ttwo$." in values["FigThreeCaption"]
    fig7 = figures.caption_of("fig7", context)
    assert fig7.startswith("Fig. 7: Critical thickness h_c/d_g at the crossover of eq. (7)")
    assert "Line: the scaling of eq. (6), h_c/d_g = k Delta^2/(D d_g)," in fig7
    seven = values["FigSevenCaption"]
    assert "the scaling of eq.~(\\ref{eq:hc}), $h_c/\\dg=k\\,\\Delta^2/(D\\dg)$" in seven
    # the words do not depend on the data: the paper's facts give the same captions
    paper_facts = {**context.caption_facts(), "fig2_grains_mm": [0.33, 0.75, 1.2]}
    for name in ("fig1", "fig3", "fig7"):
        assert figures.caption_tex(name, paper_facts) == figures.caption_tex(
            name, context.caption_facts()
        )
    # one declaration: a changed one changes both
    marked = dataclasses.replace(figures.figure("fig7"), caption=("marked ", Sym("x", "$x$")))
    real = figures.figure
    monkeypatch.setattr(figures, "figure", lambda name: marked if name == "fig7" else real(name))
    assert figures.caption_of("fig7", context) == "Fig. 7: marked x"
    assert rendered_values(**newcomer_results())["FigSevenCaption"] == "marked $x$"


def test_a_caption_escapes_the_words_of_the_data_and_keeps_its_math():
    from fakirplane.report.figures import caption_of, caption_tex

    context = newcomer_context()
    facts = {**context.caption_facts(), "forest_scenario": "slope_1 & 50%"}
    tex = caption_tex("fig8", facts)
    assert tex.startswith("Forest scenario ``slope 1 \\& 50\\%'': stability thickness $h$")
    assert "from eqs.~(\\ref{eq:forest}) and (\\ref{eq:fakirlaw})" in tex
    assert caption_of("fig8", context).startswith('Fig. 8: Forest scenario "trunks rocks": ')
    assert "($\\Delta=10.00$\\,mm)" in caption_tex("fig5", facts)


def test_a_count_and_its_noun_follow_one_rule():
    from fakirplane.words import noun_for, plural

    assert plural(1, "curve") == "one curve" and plural(2, "curve") == "two curves"
    # the noun alone, for a count written apart from it ("lines 3, 4", "1.5 degrees")
    assert noun_for(1, "line") == "line" and noun_for(3, "line") == "lines"
    assert noun_for(0, "run") == "runs" and noun_for(1.5, "degree") == "degrees"
    assert noun_for(2, "series", "series") == "series"
    assert plural(0, "plane") == "no planes" and plural(11, "plane") == "11 planes"
    assert plural(1, "curve", in_words=False) == "1 curve"
    assert plural(14, "curve", in_words=False) == "14 curves"
    assert plural(2, "series", "series") == "two series"
    # each count the text writes before its noun is written by the rule, never as "\N{} nouns"
    source = re.sub(r"\s+", " ", TEX.read_text())
    for key, noun in macros._NOUNS.items():
        name = macros.MACROS[key].name
        assert not re.search(rf"\\{name}(\{{\}})? {noun}s?\b", source), name
        assert f"\\{macros.MACROS[f'{key}_with_noun'].name}" in source, name
    values = rendered_values(**newcomer_results())
    assert values["NModelComparisonsWithNoun"] == "1 curve"
    assert values["CollapseNPlanesWithNoun"] == "1 plane"


def test_the_studys_replicates_a_design_are_one_count_where_every_design_has_as_many():
    from types import SimpleNamespace

    def replicates(fewest, most):
        values = {"estimators_n_replicates": fewest, "estimators_n_replicates_max": most}
        return macros._replicates_range(SimpleNamespace(study={"values": values}))

    assert replicates(200, 200) == "200"
    assert replicates(100, 200) == "100 to 200"
    assert replicates(None, None) is None  # no committed study: the macro prints its missing mark
