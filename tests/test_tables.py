"""LaTeX rendering: escaping of data strings, number formats, the macro registry and the tables."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import jinja2
import numpy as np
import pandas as pd
import pytest

from fakirplane.report import latex, macros, tex_tables
from fakirplane.report.latex import TexSafe, fmt, fmt_ci, fmt_sig, macro_name, tex_escape
from fakirplane.report.macros import INTEGER, TEXT, Macro, fixed, significant
from fakirplane.report.manuscript import INSTALL_HINT, tex_available
from fakirplane.study import plan as study_plan

needs_tex = pytest.mark.skipif(
    not tex_available() or shutil.which("pdftotext") is None,
    reason=f"{INSTALL_HINT}, and poppler-utils (pdftotext) for the tests",
)

HOSTILE = (
    r"\input{/etc/passwd} \immediate\write18{touch pwned} \catcode`\%=11 "
    r"$x^2$ & #1 _a ~b %c {d} <e> |f| -- ''g'' h\\i"
)


def compile_and_read(tmp_path: Path, body: str) -> str:
    """Compile ``body`` in a minimal document with the report's fonts; return the PDF's text."""
    doc = (
        "\\documentclass{article}\\usepackage[T1]{fontenc}\\usepackage{mathptmx}"
        "\\usepackage{courier}\\usepackage{booktabs,longtable}\\pdftrailerid{}\n"
        "\\begin{document}\n" + body + "\n\\end{document}\n"
    )
    (tmp_path / "t.tex").write_text(doc, encoding="utf-8")
    proc = subprocess.run(
        ["pdflatex", "-no-shell-escape", "-interaction=nonstopmode", "-halt-on-error", "t.tex"],
        cwd=tmp_path, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=120,
        env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "shell_escape": "f"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:]
    out = subprocess.run(
        ["pdftotext", "t.pdf", "-"], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    return " ".join(out.stdout.split())


# ---------------------------------------------------------------------------------------------
# escaping
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("char", "escaped"),
    [
        ("\\", r"\textbackslash{}"),
        ("{", r"\{"),
        ("}", r"\}"),
        ("$", r"\$"),
        ("&", r"\&"),
        ("#", r"\#"),
        ("^", r"\textasciicircum{}"),
        ("_", r"\_"),
        ("%", r"\%"),
        ("~", r"\textasciitilde{}"),
        ("<", r"\textless{}"),
        (">", r"\textgreater{}"),
        ("|", r"\textbar{}"),
    ],
)
def test_every_tex_special_is_escaped(char, escaped):
    assert tex_escape(f"a{char}b") == f"a{escaped}b"


def test_commands_in_data_lose_their_backslash():
    out = tex_escape(r"\input{x}\write18{rm -rf}\catcode")
    assert out == (
        r"\textbackslash{}input\{x\}\textbackslash{}write18\{rm -rf\}\textbackslash{}catcode"
    )
    # No backslash is left that starts a control word.
    assert "\\input" not in out and "\\write" not in out and "\\catcode" not in out


def test_whitespace_control_chars_ligatures_and_unicode():
    assert tex_escape("two\n\nlines\r\n\tand\x00 more ") == "two lines and more"
    assert tex_escape("a--b") == "a-{}-b"
    assert (
        tex_escape("θ ≈ 0.6, µm")
        == r"\ensuremath{\theta} \ensuremath{\approx} 0.6, \ensuremath{\mu}m"
    )
    assert tex_escape("café") == "café"
    assert tex_escape("中") == "[U+4E2D]"


def test_tex_safe_strings_pass_unchanged_and_escaping_is_not_repeated():
    safe = TexSafe(r"\ensuremath{\infty}")
    assert tex_escape(safe) is safe
    once = tex_escape("50%")
    assert tex_escape(once) == once == r"50\%"


def test_every_var_of_a_template_escapes_plain_strings():
    out = latex.render_string(r"\VAR{a} \VAR{b|tex} \VAR{c}", a="x_1", b="y&z", c=TexSafe("$q$"))
    assert out == r"x\_1 y\&z $q$"


def test_missing_template_variable_raises():
    with pytest.raises(jinja2.UndefinedError):
        latex.render_string(r"value: \VAR{missing}")
    with pytest.raises(jinja2.UndefinedError):
        latex.render_string(r"\VAR{row.missing}", row={"present": "x"})


def test_unformatted_float_in_a_template_is_refused():
    with pytest.raises(TypeError, match="fmt"):
        latex.render_string(r"\VAR{x}", x=0.1 + 0.2)
    assert latex.render_string(r"\VAR{fmt(x, 2)} \VAR{n}", x=0.1 + 0.2, n=3) == "0.30 3"


def test_latex_delimiters_leave_plain_tex_alone():
    source = "%% for i in items\n\\item \\VAR{i}\n%% endfor\n\\#{ a comment }{braces} $x$\n"
    assert latex.render_string(source, items=["a", "b"]) == "\\item a\n\\item b\n{braces} $x$\n"


@needs_tex
def test_hostile_description_prints_literally_and_runs_nothing(tmp_path):
    table = tex_tables.render_datasets_table(
        [{"dataset": "bad#id", "grain_diameter_mm": 0.5, "synthetic": False,
          "material": "sand & gravel", "description": HOSTILE, "sha256": {}}]
    )  # fmt: skip
    text = compile_and_read(tmp_path, table)
    expected = " ".join(HOSTILE.split())
    assert expected in text
    assert "bad#id" in text and "sand & gravel" in text
    assert not (tmp_path / "pwned").exists()


# ---------------------------------------------------------------------------------------------
# numbers
# ---------------------------------------------------------------------------------------------


def test_number_formats_are_fixed_and_stable():
    assert fmt(25.4349, 1) == "25.4"
    assert fmt(-0.04, 1) == "0.0"  # no negative zero
    assert fmt(-1.26, 1) == r"\ensuremath{-}1.3"
    assert fmt(np.nan) == "--" and fmt(None) == "--" and fmt("") == "--"
    assert fmt(np.inf) == r"\ensuremath{\infty}"
    assert fmt_sig(0.071234) == "0.0712"
    assert fmt_sig(5.5123) == "5.51"
    assert fmt_sig(9.996) == "10.0"
    assert fmt_sig(1234.5) == "1234"
    assert fmt_sig(np.float32(0.5)) == "0.500"


def test_value_with_interval_and_not_identified():
    assert fmt_ci(25.41, 25.12, 25.73) == "25.4 [25.1, 25.7]"
    assert fmt_ci(0.712, 0.6, 0.8, digits=2) == "0.71 [0.60, 0.80]"
    assert fmt_ci(25.4, np.nan, 25.7) == "25.4 [n.i.]"
    assert fmt_ci(np.nan, 1.0, 2.0) == "n.i."


# ---------------------------------------------------------------------------------------------
# macros
# ---------------------------------------------------------------------------------------------


def test_macro_names_are_letters_only_and_stable():
    assert macro_name("slope_ci_lo") == "SlopeCiLo"
    assert macro_name("collapse_slope") == "CollapseSlope"
    assert macro_name("dg0.75") == "DgZeroPointSevenFive"
    assert macro_name("theta1_deg") == "ThetaOneDeg"
    assert macro_name("slope-14.14") == "SlopeOneFourPointOneFour"
    assert macro_name("hc_over_dg_min") == "HcOverDgMin"


@pytest.mark.parametrize("key", ["", "a%b", "é", "__", "theta", "slope\\x"])
def test_bad_macro_keys_are_refused(key):
    with pytest.raises(ValueError):
        macro_name(key)


def entry(key: str, format: macros.Format) -> Macro:
    """A registry entry for the rendering tests (its value is given, never computed)."""
    return Macro(key, f"test macro {key}", format, lambda results: None)


def test_macros_file_escapes_sorts_and_formats():
    registry = macros.registry(
        [
            entry("slope_ci_hi", significant(3)),
            entry("collapse_slope", fixed(2)),
            entry("n_datasets", INTEGER),
            entry("method", TEXT),
            entry("beta", significant(3)),
            entry("synthetic", TEXT),
            entry("missing", fixed(2)),
        ]
    )
    out = macros.render_macros(
        {
            "slope_ci_hi": 5.812,
            "collapse_slope": 5.5123,
            "n_datasets": 18,
            "method": "cov_boot 50%",
            "beta": float("nan"),
            "synthetic": True,
            "missing": None,
        },
        registry,
    )
    lines = [line for line in out.splitlines() if line.startswith("\\newcommand")]
    assert lines == [
        r"\newcommand{\Beta}{n.i.}% beta",
        r"\newcommand{\CollapseSlope}{5.51}% collapse\_slope",
        r"\newcommand{\Method}{cov\_boot 50\%}% method",
        r"\newcommand{\Missing}{--}% missing",
        r"\newcommand{\NDatasets}{18}% n\_datasets",
        r"\newcommand{\SlopeCiHi}{5.81}% slope\_ci\_hi",
        r"\newcommand{\Synthetic}{yes}% synthetic",
    ]


def test_macro_name_collisions_and_missing_or_unregistered_keys_are_errors():
    with pytest.raises(ValueError, match="both map to"):
        macros.registry([entry("slope_lo", INTEGER), entry("slope-lo", INTEGER)])
    with pytest.raises(ValueError, match="registered twice"):
        macros.registry([entry("beta", INTEGER), entry("beta", TEXT)])
    registry = macros.registry([entry("beta", fixed(2)), entry("collapse_slope", fixed(2))])
    with pytest.raises(ValueError, match="collapse_slope"):
        macros.render_macros({"beta": 1.0}, registry)
    with pytest.raises(ValueError, match="unregistered macros: gamma"):
        macros.render_macros({"beta": 1.0, "collapse_slope": 2.0, "gamma": 3.0}, registry)
    with pytest.raises(ValueError, match="format kind"):
        macros.Format("percent")


def test_registry_names_each_macro_once_from_its_key():
    assert all(m.name == macro_name(key) for key, m in macros.MACROS.items())
    assert macros.MACROS["collapse_slope"].name == "CollapseSlope"
    assert len({m.name for m in macros.MACROS.values()}) == len(macros.MACROS)


def stand_in_results() -> dict:
    """The keyword arguments of macros.manuscript_values, small enough to check by hand."""
    fits = pd.DataFrame(
        [
            fit_row(dataset="g_0.75", n_runs=10, residual_sd_deg=0.38),
            fit_row(dataset="g_0.75", curve="stop", theta1_deg=23.0, n_runs=9, n_points=100,
                    residual_sd_deg=0.29),
            fit_row(dataset="g_0.75_D2", nail_diameter_mm=2.0, nail_spacing_mm=7.07,
                    theta1_deg=30.0, n_runs=np.nan),
        ]
    )  # fmt: skip
    per_spacing = [
        {"nail_spacing_mm": 14.14, "slope_per_mm": 0.07, "slope_ci95": [0.06, 0.08]},
        {"nail_spacing_mm": 7.07, "slope_per_mm": 0.22, "slope_ci95": [0.2, 0.24]},
    ]
    forest = {
        "inputs": {"obstacle_diameter_mm": 200, "spacing_mm": 4000, "grain_diameter_mm": 50},
        "curves": {"start": {"theta1_forest_deg": 25.6, "delta_theta1_deg": 0.16,
                             "delta_theta1_ci95_deg": [0.15, 0.17], "h_c_eq6_mm": 9475.3,
                             "crossover": True, "h_c_eq5_mm": 7910.4}},
        "extrapolation_reasons": ["D/d_g beyond the experiments", "start: h_c beyond h/d_g = 20."],
    }  # fmt: skip
    return {
        "fits": fits,
        "collapse": {"slope": 5.5, "slope_ci95": [5.1, 5.9], "h_s_over_d": 1.1,
                     "h_s_over_d_ci95": None, "per_spacing": per_spacing, "tau": 0.0133,
                     "tau_ci95": [0.011, 0.016], "rho": 0.47, "n_planes": 14},
        # one (d_g, Delta) without crossover, for both curves
        "critical": pd.DataFrame(
            {
                "grain_diameter_mm": [0.75, 1.2, 1.2, 0.75],
                "nail_spacing_mm": [7.07, 7.07, 7.07, 14.14],
                "curve": ["start", "start", "stop", "start"],
                "crossover": [True, False, False, True],
                "h_c_over_d": [0.4321, np.nan, np.nan, 228.4],
                "h_c_scaling_over_d": [0.8642, 0.43, 0.57, 228.4],
            }
        ),
        "validation": pd.DataFrame({"pass": [True, False, True]}),
        "model_comparison": pd.DataFrame(
            {"law": ["hyperbolic", "exponential"], "preferred": [True, False]}
        ),
        "two_stage": {"slope": 5.37, "slope_ci95": [5.31, 5.42]},
        # 0.75 written twice, once with a rounding error: one grain size
        "datasets": pd.DataFrame({"grain_diameter_mm": [0.75, 0.75 * (1 + 1e-9), 1.2]}),
        "published": {"quantities": [{"quantity": "collapse_slope", "value": 5.5}]},
        "forest_results": {"trunks_rocks": forest},
        "settings": {"software_version": "0.1.0", "uncertainty_method": "profile",
                     "alpha": 5.0, "alpha_sd": 1.0,
                     "design": {"validation_table": True, "compares_with_paper": True,
                                "validation_file": None, "paper_design": True,
                                "caption_facts": PAPER_CAPTION_FACTS}},
        "study": {
            "values": {
                **study_plan.manuscript_values(Path("no/such/table.csv"))["values"],
                "likelihood_collapse_slope_coverage95_small_shared": 0.9475,
            },
            "rows": [],
        },
    }  # fmt: skip


# What the figures of the paper's design draw (figures.Context.caption_facts of its catalog).
PAPER_CAPTION_FACTS = {
    "fig2_grains_mm": [0.33, 0.75, 1.2],
    "fig4_grain_mm": 0.75,
    "fig4_spacings_mm": [14.1421, 7.0711],
    "spacings_mm": [14.1421, 7.0711],
    "n_collapse_planes": 14,
    "forest_scenario": "trunks_rocks",
}


def test_manuscript_values_compute_every_registered_macro_from_the_results():
    values = macros.manuscript_values(**stand_in_results())
    assert set(values) == set(macros.MACROS)
    assert values["n_datasets"] == 3 and values["n_grain_sizes"] == 2
    assert values["n_runs"] == 10  # start curves only; a missing count is 0
    assert values["n_points"] == 340
    assert values["theta1_start_minus_stop_deg"] == pytest.approx(25.41 - 23.0)
    assert values["tan_theta1_max"] == pytest.approx(np.tan(np.radians(25.41)))  # no nails only
    assert values["spacing_wide_mm"] == 14.14 and values["slope_dense_per_mm"] == 0.22
    assert values["n_validated_pass"] == 2 and values["n_prefer_hyperbolic"] == 1
    assert values["forest_scenario"] == "trunks rocks"
    # the reasons as sentences, each closed once
    assert values["forest_caveat"] == "D/d_g beyond the experiments. start: h_c beyond h/d_g = 20."
    out = macros.render_macros(values)
    # A study number not measured prints "--"; one measured, its value in the macro's format.
    assert r"\newcommand{\EstimatorsNDesigns}{--}% estimators\_n\_designs" in out
    assert r"\newcommand{\LikelihoodCollapseSlopeCoverageNineFiveSmallShared}{0.95}%" in out
    assert r"\newcommand{\CollapseTau}{0.0133}%" in out
    assert r"\newcommand{\TwoStageSlope}{5.37}%" in out
    assert values["sigma_start_max"] == pytest.approx(0.38)  # planes without nails only
    assert r"\newcommand{\HsOverDgCiLo}{n.i.}% hs\_over\_dg\_ci\_lo" in out  # not identified
    assert r"\newcommand{\PublishedSlopeWidePerMm}{n.i.}" in out  # absent from published.yaml
    assert r"\newcommand{\HcOverDgMin}{0.432}" in out and r"\newcommand{\ForestHCMm}{7910}" in out
    assert r"\newcommand{\ForestHCScalingMm}{9475}" in out
    assert values["n_hc_cases"] == 4 and values["n_hc_crossover"] == 2
    assert values["n_hc_no_crossover"] == 2 and values["forest_crossover"] == 1
    none = "grains of 1.2 mm on the 7.07 mm lattice (both curves)"
    assert values["hc_no_crossover_cases"] == none
    assert values["hc_scaling_ratio_min"] == pytest.approx(1.0)
    assert values["hc_scaling_ratio_max"] == pytest.approx(2.0)
    assert r"\newcommand{\ForestCaveat}{D/d\_g beyond the experiments. start: h\_c" in out


def test_templates_are_read_from_the_installed_package():
    assert latex.render_template("macros.tex.j2", macros=[]).startswith("% Generated by")
    with pytest.raises(jinja2.TemplateNotFound):
        latex.render_template("no_such_table.tex.j2")


# ---------------------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------------------


def fit_row(**over) -> dict:
    row = {
        "dataset": "glass_0.75", "curve": "start", "grain_diameter_mm": 0.75,
        "nail_diameter_mm": np.nan, "nail_spacing_mm": np.nan,
        "theta1_deg": 25.41, "theta1_lo_deg": 25.1, "theta1_hi_deg": 25.7,
        "theta2_deg": 46.9, "theta2_lo_deg": 45.0, "theta2_hi_deg": 48.8,
        "lambda_mm": 0.712, "lambda_lo_mm": 0.61, "lambda_hi_mm": 0.83,
        "fixed": "", "identified": True, "n_points": 120,
    }  # fmt: skip
    row.update(over)
    return row


def data_rows(tex: str) -> list[str]:
    """The body rows of a rendered longtable (after its head and foot definitions)."""
    lines = tex.splitlines()
    body = lines[lines.index("\\endfoot") + 1 : lines.index("\\end{longtable}")]
    return [line for line in body if " & " in line]


def test_fits_table_shows_values_cis_fixed_marks_and_not_identified():
    fits = pd.DataFrame(
        [
            fit_row(),
            fit_row(dataset="glass_0.75_D2_S7", curve="stop", nail_diameter_mm=2.0,
                    nail_spacing_mm=7.07, theta1_deg=29.8, theta1_lo_deg=29.5,
                    theta1_hi_deg=30.2, theta2_lo_deg=np.nan, theta2_hi_deg=np.nan,
                    lambda_lo_mm=np.nan, lambda_hi_mm=np.nan, fixed="theta2_deg;lambda_mm"),
            fit_row(dataset="glass_1.2", theta2_deg=np.nan, theta2_lo_deg=np.nan,
                    theta2_hi_deg=np.nan, identified="False", reasons="theta2 beyond data"),
        ]
    )  # fmt: skip
    out = tex_tables.render_fits_table(fits)
    rows = data_rows(out)
    assert rows[0] == (
        r"glass\_0.75 & start & 0.75 & -- & \ensuremath{\infty} & 25.4 [25.1, 25.7] & "
        r"46.9 [45.0, 48.8] & 0.71 [0.61, 0.83] & 120 \\"
    )
    assert r"& 2.0 & 7.07 & 29.8 [29.5, 30.2] & 46.9\textsuperscript{$\dagger$} & " in rows[1]
    assert rows[2].startswith(r"glass\_1.2\textsuperscript{*} & start")
    assert " & n.i. & " in rows[2]
    assert r"glass\_1.2 (start): theta2 beyond data." in out
    assert "nan" not in out.lower()


def test_fits_table_requires_the_contract_columns():
    with pytest.raises(ValueError, match="lambda_hi_mm"):
        tex_tables.render_fits_table(pd.DataFrame([fit_row()]).drop(columns="lambda_hi_mm"))


def test_validation_table_digits_follow_the_published_value():
    df = pd.DataFrame(
        {
            "quantity": ["slope Delta=7 mm", "theta_1m, d_g=0.75"],
            "source": ["Fig. 5", "Fig. 2"],
            "published": [0.22, 25.4],
            "reproduced": [0.2234, 26.31],
            "ci_lo": [0.21, np.nan],
            "ci_hi": [0.24, np.nan],
            "tolerance": [0.02, 0.5],
            "pass": [True, "False"],
            "paper_method": [0.2151, 25.62],
            "paper_method_pass": [True, True],
        }
    )
    out = tex_tables.render_validation_table(df)
    rows = data_rows(out)
    assert rows[0] == (
        r"slope Delta=7 mm & Fig. 5 & 0.22 & 0.223 & [0.210, 0.240] & 0.02 & yes & 0.215 \\"
    )
    assert rows[1] == (
        r"theta\_1m, d\_g=0.75 & Fig. 2 & 25.4 & 26.31 & -- & 0.5 & \textbf{no} & 25.62 \\"
    )
    assert "1 of 2 are within tolerance" in out
    assert "paper's own procedure" in out and "(2 within tolerance)" in out
    with_unit = tex_tables.render_validation_table(df.assign(unit=["1/mm", "deg"]))
    assert data_rows(with_unit)[0].startswith(r"slope Delta=7 mm & 1/mm & Fig. 5 & 0.22 & ")
    assert r"quantity & unit & source" in with_unit
    assert r"Values published by \cite{benito2012}" in out and "pub-" in out
    # A validation file of the project's own: its numbers, named as its own, not the paper's.
    own = tex_tables.render_validation_table(
        df, own_file="config/my_validation.yaml", own_cite="our lab, 2025 runs & notes"
    )
    assert data_rows(own) == rows
    assert "benito2012" not in own and "published" not in own and "pub-" not in own
    assert r"The numbers of the project's own validation file," in own
    assert r"\texttt{config/my\_validation.yaml} (our lab, 2025 runs \& notes)" in own
    assert own.count(r"ex-\\pected") == 2  # the header of the first page and of the next


def test_model_comparison_pivots_laws_and_bolds_the_lowest():
    df = pd.DataFrame(
        [
            ["g_0.75", "start", "hyperbolic", -210.24, -200.1, True],
            ["g_0.75", "start", "exponential", -190.7, -180.55, False],
            ["g_1.2", "stop", "hyperbolic", -50.0, -45.0, "exponential"],
            ["g_1.2", "stop", "exponential", -60.0, -55.0, "exponential"],
        ],
        columns=["dataset", "curve", "law", "aic", "bic", "preferred"],
    )
    out = tex_tables.render_model_comparison_table(df)
    rows = data_rows(out)
    assert rows[0] == (
        r"g\_0.75 & start & \textbf{\ensuremath{-}210.2} & \ensuremath{-}190.7 & "
        r"\textbf{\ensuremath{-}200.1} & \ensuremath{-}180.6 & hyperbolic \\"
    )
    assert rows[1].endswith(r"\textbf{\ensuremath{-}55.0} & exponential \\")
    assert r"\begin{longtable}{@{}llrrrrl@{}}" in out


def test_datasets_table_shortens_checksums_and_marks_synthetic():
    class FakeDataset:  # the attributes of a loaded dataset
        id = "glass_0.33_bare"
        metadata = {"grain_diameter_mm": 0.33, "nail_diameter_mm": None,
                    "nail_spacing_mm": None, "synthetic": True, "material": "glass beads",
                    "description": "bench"}  # fmt: skip
        sha256 = {"dataset.yaml": "ab" * 32, "avalanches.csv": "0123456789abcdef" * 4}

    fakir = {
        "dataset": "g_D2",
        "grain_diameter_mm": 0.75,
        "nail_diameter_mm": 2.0,
        "nail_spacing_mm": 7.0711,
        "synthetic": False,
        "sha256": {"x.csv": "not-a-hash"},
    }
    out = tex_tables.render_datasets_table([FakeDataset(), fakir])
    assert (
        r"glass\_0.33\_bare & 0.33 & no nails & yes & avalanches.csv~\texttt{0123456789ab}"
        r"\newline dataset.yaml~\texttt{abababababab} \\*" in out
    )
    assert "0123456789abc" not in out
    assert r"$D=2.0$, $\Delta=7.07$\,mm & no & x.csv~\texttt{not-a-hash} (not a SHA-256)" in out


@needs_tex
def test_all_tables_compile_together(tmp_path):
    fits = pd.DataFrame([fit_row(description="x")])
    body = "\n".join(
        [
            macros.render_macros(
                {"collapse_slope": 5.5, "label": "a_b & c"},
                macros.registry([entry("collapse_slope", fixed(2)), entry("label", TEXT)]),
            ),
            r"Slope \CollapseSlope{} and \Label.",
            tex_tables.render_fits_table(fits),
            tex_tables.render_model_comparison_table(
                pd.DataFrame([["d", "start", "hyperbolic", -1.0, -2.0, True]],
                             columns=["dataset", "curve", "law", "aic", "bic", "preferred"])
            ),
        ]
    )  # fmt: skip
    text = compile_and_read(tmp_path, body)
    assert "Slope 5.50 and a_b & c." in text
    assert "25.4 [25.1, 25.7]" in text


def study_row(**over) -> dict:
    """A row of results/benchmarks/collapse_estimators.csv, as csv.DictReader reads it."""
    row = {
        "design": "small_shared", "estimator": "likelihood", "setting": "correlated/hksj",
        "parameter": "collapse_slope", "curve": "", "reported": "True", "bias": "0.0123",
        "bias_se": "0.0261", "rmse": "0.3689", "coverage95": "0.93", "coverage95_lo": "0.885",
        "coverage95_hi": "0.961", "sd_over_spread": "1.013", "seconds_per_replicate": "2.41",
    }  # fmt: skip
    row.update(over)
    return row


def test_estimators_table_shows_each_design_and_estimator_with_exact_coverage():
    rows = [
        study_row(),
        study_row(setting="independent/wald", reported="False", coverage95="0.75",
                  coverage95_lo="0.684", coverage95_hi="0.808"),
        study_row(estimator="two_stage", setting="none", reported="False"),
        study_row(parameter="theta2_deg", curve="stop"),  # not a slope row: not in this table
    ]  # fmt: skip
    body = data_rows(tex_tables.render_estimators_table(rows))
    assert body[0] == (
        r"small shared & reported & 0.012 $\pm$ 0.03 & 0.369 & 0.930 [0.885, 0.961] & 1.01 & "
        r"2.4 \\"
    )
    # An exact interval that excludes 0.95 is starred.
    assert body[1].startswith(r"small shared & independent, normal & ")
    assert "0.750 [0.684, 0.808]$^*$" in body[1]
    assert body[2].startswith(r"small shared & two-stage & ") and len(body) == 3


def test_plane_coverage_table_has_a_row_per_design_and_curve():
    rows = [
        study_row(parameter=p, curve=c, coverage95=v, coverage95_lo="0.9", coverage95_hi="0.97")
        for p, v in (("theta1_deg", "0.94"), ("theta2_deg", "0.9"), ("lambda_mm", "0.95"),
                     ("theta1_fakir_deg", "0.96"))
        for c in ("start", "stop")
    ] + [study_row(estimator="two_stage", setting="none", parameter="theta2_deg", curve="stop",
                   coverage95="0.8", coverage95_lo="0.75", coverage95_hi="0.85")]  # fmt: skip
    body = data_rows(tex_tables.render_plane_coverage_table(rows))
    assert body[0] == r"small shared & start & 0.940 & 0.900 & 0.950 & 0.960 & -- \\"
    assert body[1] == r"small shared & stop & 0.940 & 0.900 & 0.950 & 0.960 & 0.800$^*$ \\"
