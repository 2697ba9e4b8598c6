"""The study tables the documents quote are the committed CSVs' (report/doc_tables.py): each block
between `generated` markers equals what the generator makes of results/benchmarks/ as it is."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
from conftest import REPO

from fakirplane.report import doc_tables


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


def test_a_rerun_study_changes_the_documents_tables(copy_of_documents):
    root = copy_of_documents
    csv = root / doc_tables.BENCHMARKS / "speed_accuracy.csv"
    table = pd.read_csv(csv)
    default = table["default"].astype(bool) & (table["parameter"] == "theta2_deg")
    assert default.sum() == 1
    table.loc[default, "coverage95"] = 0.5
    table.to_csv(csv, index=False)
    assert doc_tables.main(["--check", "--root", str(root)]) == 1
    assert doc_tables.main(["--root", str(root)]) == 0
    assert doc_tables.main(["--check", "--root", str(root)]) == 0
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
    assert line == "| d | 0.950 [0.90, 0.97] | 1.00 | **0.700** | 0.930 | **0.940** | 0.960 |  |"


def test_an_unknown_block_is_named():
    with pytest.raises(ValueError, match="unknown generated block 'guess'"):
        doc_tables.regenerated(
            "<!-- generated: guess -->\nx\n<!-- end generated: guess -->\n", REPO
        )
