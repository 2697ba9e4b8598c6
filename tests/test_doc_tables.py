"""The study tables the documents quote are the committed CSVs' (report/doc_tables.py): each block
between `generated` markers equals what the generator makes of results/benchmarks/ as it is."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
import yaml
from conftest import REPO

from fakirplane.report import doc_tables
from fakirplane.words import number_word


def test_every_document_quotes_the_committed_study_tables():
    found = []
    for document in doc_tables.DOCUMENTS:
        text = (REPO / document).read_text(encoding="utf-8")
        found += doc_tables.block_names(text)
        # a stale block: python -m fakirplane.report.doc_tables writes it anew from the CSV
        assert doc_tables.regenerated(text, REPO / doc_tables.BENCHMARKS) == text, document
    assert sorted(set(found)) == sorted(doc_tables.BLOCKS)


@pytest.fixture
def copy_of_documents(tmp_path):
    for document in doc_tables.DOCUMENTS:
        (tmp_path / document).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO / document, tmp_path / document)
    shutil.copytree(REPO / doc_tables.BENCHMARKS, tmp_path / doc_tables.BENCHMARKS)
    return tmp_path


def test_a_rerun_study_changes_the_documents_tables(copy_of_documents, capsys):
    root = copy_of_documents
    csv = root / doc_tables.BENCHMARKS / "speed_accuracy.csv"
    table = pd.read_csv(csv)
    default = table["default"].astype(bool) & (table["parameter"] == "theta2_deg")
    assert default.sum() == 1
    table.loc[default, "coverage95"] = 0.5
    table.to_csv(csv, index=False)
    capsys.readouterr()
    assert doc_tables.main(["--check", "--root", str(root)]) == 1
    # the one table the coverage is in is named, not the default's RMSE beside it
    expected = (
        "docs/uncertainty.md: table speed_accuracy_coverage differs from results/benchmarks/\n"
    )
    assert capsys.readouterr().err == expected
    assert doc_tables.main(["--root", str(root)]) == 0
    assert "table speed_accuracy_coverage written anew from" in capsys.readouterr().err
    assert doc_tables.main(["--check", "--root", str(root)]) == 0
    assert capsys.readouterr().err == ""
    text = (root / "docs/uncertainty.md").read_text(encoding="utf-8")
    (row,) = [line for line in text.splitlines() if line.startswith("| **profile likelihood**")]
    assert row.split(" | ")[3] == "0.500"
    # only the block moved: the text around it is the committed document's
    before = (REPO / "docs/uncertainty.md").read_text(encoding="utf-8").splitlines()
    assert [a for a, b in zip(before, text.splitlines(), strict=True) if a != b] == [
        line for line in before if line.startswith("| **profile likelihood**")
    ]


def test_a_coverage_below_95_percent_beyond_its_monte_carlo_error_is_bold():
    rows = []
    for estimator, setting, coverage, hi in [
        ("likelihood", "correlated/hksj", 0.95, 0.97),
        ("likelihood", "independent/wald", 0.70, 0.76),
        ("likelihood", "correlated/wald", 0.93, 0.96),
        ("likelihood", "correlated/profile", 0.94, 0.9499),
        ("two_stage", "none", 0.96, 0.98),
    ]:
        rows.append(
            {
                "design": "d",
                "estimator": estimator,
                "setting": setting,
                "parameter": "collapse_slope",
                "reported": setting == "correlated/hksj",
                "coverage95": coverage,
                "coverage95_lo": coverage - 0.05,
                "coverage95_hi": hi,
                "sd_over_spread": 1.0,
                "efficiency_crlb_mse": float("nan"),
            }
        )
    line = doc_tables.collapse_slope_coverage(pd.DataFrame(rows)).splitlines()[-1]
    assert line == "| d | 0.950 [0.90, 0.97] | 1.00 | **0.700** | 0.930 | **0.940** | 0.960 | |"


def test_an_unknown_block_is_named(copy_of_documents, capsys):
    with pytest.raises(ValueError, match="unknown generated block 'guess'"):
        doc_tables.regenerated(
            "<!-- generated: guess -->\nx\n<!-- end generated: guess -->\n", REPO
        )
    # from the command line: every such marker named with its document, nothing written
    document = copy_of_documents / "docs/detection.md"
    text = document.read_text(encoding="utf-8").replace(
        "generated: detection_trade_family -->", "generated: detection_trade_familly -->"
    )
    document.write_text(text, encoding="utf-8")
    capsys.readouterr()
    assert doc_tables.main(["--root", str(copy_of_documents)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("docs/detection.md: unknown generated block 'detection_trade_familly'\n")
    assert "fix: name one of speed_accuracy_coverage, " in err and "Traceback" not in err
    assert document.read_text(encoding="utf-8") == text


# ------------------------------------------------------------------ numbers quoted in the prose

# The prose of docs/uncertainty.md reads numbers off the study tables; each quote below is its
# sentence with the numbers left out, filled from the committed CSVs as the text writes them.
# A study run again that moves a number fails here until its sentence is read again.


def _f(digits):
    return lambda x: f"{float(x):.{digits}f}".replace("-", "−")


def _short(x) -> str:
    """0.940 -> 0.94, 0.985 -> 0.985 (the prose's ranges drop trailing zeros)."""
    return f"{float(x):.3f}".rstrip("0").rstrip(".")


def _signed(digits):
    return lambda x: f"{float(x):+.{digits}f}".replace("-", "−")


@pytest.fixture(scope="module")
def study():
    benchmarks = REPO / doc_tables.BENCHMARKS
    speed = pd.read_csv(benchmarks / "speed_accuracy.csv")
    estimators = pd.read_csv(benchmarks / "collapse_estimators.csv")
    estimators["curve"] = estimators["curve"].fillna("")

    def method(name, setting, parameter, column="coverage95"):
        rows = speed[
            (speed["method"] == name)
            & (speed["setting"] == setting)
            & (speed["parameter"] == parameter)
        ]
        (value,) = rows[column]
        return value

    def estimator(design, est, setting, parameter="collapse_slope", column="coverage95", curve=""):
        e = estimators
        rows = e[
            (e["design"] == design)
            & (e["estimator"] == est)
            & (e["setting"] == setting)
            & (e["parameter"] == parameter)
            & (e["curve"] == curve)
        ]
        (value,) = rows[column]
        return value

    return speed, estimators, method, estimator


def _quotes(study) -> list[str]:
    speed, e, method, estimator = study
    f2, f3 = _f(2), _f(3)
    slope = e[e["parameter"] == "collapse_slope"]
    reported = slope[slope["reported"].astype(bool)]
    two_stage = slope[slope["estimator"] == "two_stage"]
    on_line = reported[reported["efficiency_crlb_mse"].notna()]
    paper_on_line = two_stage[two_stage["efficiency_crlb_mse"].notna()]
    theta2_paper = e[(e["estimator"] == "two_stage") & (e["parameter"] == "theta2_deg")]
    theta2_ours = e[(e["estimator"] == "likelihood") & (e["parameter"] == "theta2_deg")]
    shared = slope[(slope["setting"] == "shared/hksj") & slope["design"].str.startswith("bundled")]
    packing = e[(e["design"] == "small_unstated_sd") & (e["parameter"] == "packing_rel_sd")]
    (packing,) = packing.to_dict("records")
    hksj = "likelihood", "correlated/hksj"
    # the facts the sentences state in words
    assert (theta2_paper["bias"] < 0).all()  # "biased low on every one"
    # "within 2 se on every design but small_outliers_drained"
    beyond = reported[reported["bias"].abs() >= 2 * reported["bias_se"]]
    assert list(beyond["design"]) == ["small_outliers_drained"]
    (drained,) = beyond.to_dict("records")
    # the designs whose bench contaminates the logs (early triggers, layers let out early)
    designs = yaml.safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))["study"][
        "designs"
    ]
    contaminated = {
        name
        for name, design in designs.items()
        if {"early_trigger_share", "outlier_share"} & set(design.get("bench") or {})
    }

    def span(rows, where):
        values = rows.loc[where.reindex(rows.index, fill_value=False), "efficiency_crlb_mse"]
        return f"{f2(values.min())}–{f2(values.max())}"

    clean = ~slope["design"].isin(contaminated)
    p, paper = ("profile", "none"), ("two_stage", "none")
    slope_coverage = speed.loc[speed["parameter"] == "collapse_slope", "coverage95"]
    assert (slope_coverage > 0.95).all()  # "over-covered by every method"
    # "of the three methods measured on 100 replicates [profile] is the closest to 95% for θ2
    # and λ, though not for θ1, where covariance is closer (all three within the ±4 points)"
    hundred = speed[speed["n_replicates"] == 100]
    assert sorted(set(hundred["method"])) == ["bootstrap", "covariance", "profile"]
    for parameter, closest in (
        ("theta1_deg", "covariance"),
        ("theta2_deg", "profile"),
        ("lambda_mm", "profile"),
    ):
        rows = hundred[hundred["parameter"] == parameter]
        off = (rows["coverage95"] - 0.95).abs()
        assert rows.loc[off.idxmin(), "method"] == closest, parameter
        assert rows["coverage95"].max() - rows["coverage95"].min() < 0.04, parameter
    return [
        f"Profile, the default, covers θ1 ({f3(method(*p, 'theta1_deg'))}) but θ2 only "
        f"{f3(method(*p, 'theta2_deg'))} [{f3(method(*p, 'theta2_deg', 'coverage95_lo'))}, "
        f"{f3(method(*p, 'theta2_deg', 'coverage95_hi'))}] and λ {f3(method(*p, 'lambda_mm'))}",
        f"(θ2 {f3(method('covariance', 'none', 'theta2_deg'))} and "
        f"{f3(method('bootstrap', 'n_boot=100', 'theta2_deg'))})",
        f"biased low on every one ({f2(theta2_paper['bias'].max())}° to "
        f"{f2(theta2_paper['bias'].min())}°), while the likelihood's covers "
        f"{f2(theta2_ours['coverage95'].min())}–{f2(theta2_ours['coverage95'].max())}",
        "The collapse slope is over-covered ("
        + " to ".join(f2(x) for x in slope_coverage.agg(["min", "max"]))
        + ") by every method",
        f"covers {f3(estimator('small_shared', 'likelihood', 'independent/wald'))} where they "
        f"share one offset, and the paper's line {f3(estimator('small_shared', *paper))}",
        f"with a normal interval that reaches "
        f"{f3(estimator('small_shared', 'likelihood', 'correlated/wald'))}",
        f"`collapse.interval: hksj`) {f3(estimator('small_shared', *hksj))}.",
        "the independent variant covers "
        f"{f3(estimator('bundled', 'likelihood', 'independent/wald'))}",
        f"HKSJ interval covers {_short(reported['coverage95'].min())}–"
        f"{_short(reported['coverage95'].max())} on all {number_word(reported['design'].nunique())}"
        f" designs, its sd is {f2(reported['sd_over_spread'].min())}–"
        f"{f2(reported['sd_over_spread'].max())} of the spread",
        f"reaches {_short(estimator('small_shared', 'likelihood', 'correlated/profile'))} on "
        "`small_shared`",
        f"its HKSJ sd is {_f(1)(shared['sd_over_spread'].min())}–"
        f"{_f(1)(shared['sd_over_spread'].max())} times the spread",
        f"its relative sd is off by {_signed(4)(packing['bias'])} ± {_f(4)(packing['bias_se'])} "
        f"and its interval covers {f3(packing['coverage95'])} [{f2(packing['coverage95_lo'])}, "
        f"{f2(packing['coverage95_hi'])}] of the {packing['n_estimates']} series",
        f"CRLB²/MSE is {span(on_line, clean)} on the clean designs",
        f"against {span(paper_on_line, clean)} for the paper's procedure, and "
        f"{span(on_line, ~clean)} on the contaminated ones, against {span(paper_on_line, ~clean)}",
        "within 2 se on every design but `small_outliers_drained` "
        f"({_signed(3)(drained['bias'])} ± {_f(3)(drained['bias_se'])}, "
        f"{_f(2)(drained['bias'] / drained['bias_se'])} se); over all "
        f"{number_word(reported['design'].nunique())} it is {_signed(3)(reported['bias'].min())} "
        f"to {_signed(3)(reported['bias'].max())}",
        f"the slope covers {f3(estimator('bundled_independent_conditioned', *hksj))} with it and "
        f"{f3(estimator('bundled_independent', *hksj))} without, the bottom plane's starting θ1 "
        f"{f3(estimator('bundled_independent_conditioned', *hksj, 'theta1_deg', curve='start'))}"
        f" and {f3(estimator('bundled_independent', *hksj, 'theta1_deg', curve='start'))}",
    ]


def test_the_numbers_the_prose_quotes_are_the_committed_tables(study):
    text = " ".join((REPO / "docs/uncertainty.md").read_text(encoding="utf-8").split())
    quotes = _quotes(study)
    missing = [q for q in quotes if q not in text]
    assert len(quotes) == 16 and not missing, missing


def test_the_numbers_the_detection_prose_quotes_are_the_committed_trade():
    """docs/detection.md's sentences on the rates detector's rows, filled from
    detection_trade.csv as the text writes them (the largest shifts in interval widths)."""
    trade = pd.read_csv(REPO / doc_tables.BENCHMARKS / "detection_trade.csv").set_index("condition")
    f2, f3 = _f(2), _f(3)

    def shifts(condition, suffix="_max"):
        row = trade.loc[condition]
        return " / ".join(f2(row[f"{p}_shift{suffix}"]) for p in ("theta1", "theta2", "lambda"))

    def theta2(condition):
        return f2(trade.loc[condition, "theta2_shift_max"])

    rates = trade[~trade.index.str.startswith("family_")]
    ms = 1000 * rates["detect_seconds_per_run"]
    eight_sd = trade.loc["noise_0.2g_threshold_8sd"]
    quotes = [
        f"The fits move by at most {theta2('default')} of an interval width** (θ2) and the "
        f"collapse slope by {f3(trade.loc['default', 'slope_shift'])}",
        f"`perfect_detection` fits the traces' own true events and moves by "
        f"{theta2('perfect_detection')} (θ2)",
        f"nearly all of the control's {theta2('perfect_detection')} is the finer angles'",
        f"With a perfect detector the fits then move by up to "
        f"{theta2('tilt_on_during_flow_perfect')} (θ2), with the detector by up to "
        f"{theta2('tilt_on_during_flow')}:",
        f"the detected events move the fits by at most {shifts('default', '_own_max')} of an "
        f"interval (θ1 / θ2 / λ) and the slope by {f3(trade.loc['default', 'slope_shift_own'])}",
        f"and so does θ2's shift ({theta2('noise_0.02g')}, {theta2('noise_0.1g')}, "
        f"{theta2('noise_0.2g')})",
        f"(8 sd at 0.2 g: {100 * eight_sd['missed_false_fraction']:.1f} %, θ2 "
        f"{theta2('noise_0.2g_threshold_8sd')})",
        f"(θ1 / θ2 / λ {shifts('tilt_log_1hz')}, slope "
        f"{f3(trade.loc['tilt_log_1hz', 'slope_shift'])}, against {shifts('default')} and "
        f"{f3(trade.loc['default', 'slope_shift'])})",
        f"**Cost:** {ms.min():.1f}-{ms.max():.0f} ms per run on one core",
    ]
    text = " ".join((REPO / "docs/detection.md").read_text(encoding="utf-8").split())
    missing = [q for q in quotes if q not in text]
    assert not missing, missing


def test_a_folder_that_is_not_the_repository_is_named(tmp_path, capsys):
    assert doc_tables.main(["--check", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"not the repository's root: {tmp_path.resolve()} has no ")
    assert "docs/uncertainty.md" in err and "fix: run from the repository's root" in err
