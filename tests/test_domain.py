"""The rules of the domain, each written once: grain equality, planes, groups and references."""

from pathlib import Path

import pytest

from fakirplane.domain import (
    PAPER_GRAINS_MM,
    Entry,
    Plane,
    bottom_rows,
    build_catalog,
    compares_with_paper,
    datasets_are_the_papers,
    forest_abscissa,
    is_fakir,
    is_fakir_spacing,
    parse_flag,
    same_grain,
    scatter_caveat,
    shown_grain_mm,
    shown_grains_mm,
)
from fakirplane.errors import InputError


def entry(dataset_id, grain, spacing=None, diameter=2.0):
    metadata = {
        "grain_diameter_mm": grain,
        "nail_diameter_mm": None if spacing is None else diameter,
        "nail_spacing_mm": spacing,
    }
    return Entry(dataset_id, Path("raw") / dataset_id, metadata)


def test_grain_equality_is_relative_one_in_a_million():
    assert same_grain(0.75, 0.75 * (1 + 5e-7)) and same_grain(120.0, 120.0 * (1 - 9e-7))
    assert not same_grain(0.75, 0.75 * (1 + 1e-5))
    assert not same_grain(0.13, 0.1300002)


@pytest.mark.parametrize(
    "spacing, fakir",
    [(7.07, True), (None, False), (float("nan"), False), ("", False), ("14.14", True)],
)
def test_a_fakir_plane_is_a_finite_nail_spacing(spacing, fakir):
    assert is_fakir_spacing(spacing) is fakir
    assert is_fakir({"nail_spacing_mm": spacing}) is fakir


def test_planes_and_the_collapse_abscissa():
    from fakirplane.domain import NO_NAILS_KEY
    from fakirplane.report.style import plane_key

    for none in (None, float("nan"), ""):
        # every spelling of "no nails" gives the one key, the figures' as well as the catalog's
        assert Plane.of({"nail_spacing_mm": none}).key == NO_NAILS_KEY == plane_key(none, none)
    fakir = Plane.of({"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0710678})
    assert fakir.is_fakir and fakir.key == (2.0, 7.0710678) == plane_key(2.0, 7.0710678)
    assert sorted([fakir.key, NO_NAILS_KEY], key=lambda k: -k[1])[0] == NO_NAILS_KEY
    assert forest_abscissa(2.0, 10.0, 0.5) == 2.0 * 0.5 / 10.0**2
    assert forest_abscissa(None, None, 0.5) == 0.0
    triangular = forest_abscissa(2.0, 10.0, 0.5, lattice="triangular")
    assert triangular == pytest.approx(2.0 * 0.5 * 2 / (3**0.5 * 100.0))


def test_each_fakir_group_is_linked_once_to_its_bottom_reference():
    catalog = build_catalog(
        [
            entry("b05", 0.5),
            entry("b075", 0.75),
            entry("f075", 0.75 * (1 + 5e-7), spacing=7.07),
            entry("f075wide", 0.75, spacing=14.14),
        ]
    )
    assert catalog.reference == {"f075": "b075", "f075wide": "b075"}
    assert catalog.bottom_groups() == ["b05", "b075"]
    assert catalog.groups_with_grain(0.75) == ["b075", "f075", "f075wide"]


def test_a_rows_is_fakir_column_is_the_word_and_the_spacing_only_its_fallback():
    import numpy as np
    import pandas as pd

    # the column wins, whatever the spacing says
    assert is_fakir({"is_fakir": False, "nail_spacing_mm": 7.07}) is False
    assert is_fakir({"is_fakir": np.True_, "nail_spacing_mm": float("nan")}) is True
    assert is_fakir({"is_fakir": "True", "nail_spacing_mm": None}) is True
    assert is_fakir({"is_fakir": 1.0, "nail_spacing_mm": None}) is True
    # an empty cell (None, NaN, pandas' NA) falls back to the spacing, as metadata does
    for empty in (None, float("nan"), pd.NA):
        assert is_fakir({"is_fakir": empty, "nail_spacing_mm": 7.07}) is True
        assert is_fakir({"is_fakir": empty, "nail_spacing_mm": float("nan")}) is False
    assert is_fakir({"nail_spacing_mm": 14.14}) and not is_fakir({"nail_spacing_mm": None})
    assert parse_flag(0.0) is False and parse_flag(2.0) is None
    table = pd.DataFrame(
        {
            "dataset": list("abc"),
            "nail_spacing_mm": [7.07, None, 7.07],
            "is_fakir": [False, pd.NA, True],
        },
        index=[10, 3, 7],
    )
    assert list(bottom_rows(table)["dataset"]) == ["a", "b"]
    # an empty table keeps its columns
    assert list(bottom_rows(table.iloc[:0]).columns) == ["dataset", "nail_spacing_mm", "is_fakir"]


def test_series_come_in_the_order_of_their_grain_sizes_not_of_their_ids():
    catalog = build_catalog([entry("b10", 10.0), entry("b2", 2.0), entry("b05", 0.5)])
    assert sorted(catalog.series) == ["dg0.5", "dg10", "dg2"]  # ids sort as text
    assert catalog.series_by_grain() == ["dg0.5", "dg2", "dg10"]


def test_a_fakir_plane_without_reference_is_named_with_the_sizes_available():
    with pytest.raises(InputError) as err:
        build_catalog([entry("b05", 0.5), entry("b075", 0.75), entry("f", 0.9, spacing=7.07)])
    text = str(err.value)
    assert "raw/f/dataset.yaml" in text and "grain_diameter_mm=0.9" in text
    assert "0.5, 0.75" in text and "add a dataset of the same grains" in text


def test_duplicates_are_refused_unless_pooled_and_a_pooled_bottom_is_the_reference():
    entries = [entry("b", 0.75), entry("b_repeat", 0.75), entry("f", 0.75, spacing=7.07)]
    with pytest.raises(InputError, match="2 datasets share grain_diameter_mm=0.75"):
        build_catalog(entries)
    catalog = build_catalog(entries, pool_duplicates=True)
    assert catalog.groups["b+b_repeat"] == ["b", "b_repeat"]
    assert catalog.reference == {"f": "b+b_repeat"}
    with pytest.raises(InputError, match="also used by"):
        build_catalog([entry("b", 0.75), Entry("b", Path("elsewhere/b"), {"grain_diameter_mm": 1})])


def test_grain_key_joins_what_same_grain_calls_equal():
    import pandas as pd

    from fakirplane.domain import grain_key

    assert grain_key(0.75) == grain_key(0.75 * (1 + 1e-9)) == 0.75
    assert grain_key(0.75) != grain_key(0.751)
    written = pd.Series([0.13, 0.2, 0.7500000001])  # as a table reads them back
    assert list(grain_key(written)) == [0.13, 0.2, 0.75]
    left = pd.DataFrame({"grain_diameter_mm": grain_key(written), "a": [1, 2, 3]})
    right = pd.DataFrame({"grain_diameter_mm": [grain_key(0.75)], "b": [9]})
    assert left.merge(right, on="grain_diameter_mm")["a"].tolist() == [3]


def test_one_parser_reads_every_yes_no_cell():
    import numpy as np
    import pandas as pd

    from fakirplane.domain import parse_flag

    for yes in (True, np.True_, 1, np.int64(1), "True", " yes ", "PASS", "ok"):
        assert parse_flag(yes) is True, yes
    for no in (False, np.False_, 0, "false", "No", "fail"):
        assert parse_flag(no) is False, no
    for empty in (None, float("nan"), pd.NA, "", "  ", "maybe"):
        assert parse_flag(empty) is None, empty
        assert parse_flag(empty, missing=True) is True
        assert parse_flag(empty, missing=False) is False


def test_read_table_types_the_flag_columns_of_a_contract(tmp_path):
    """A contract's yes/no columns come back as booleans (an empty cell NA), whatever words
    wrote them; other columns are left as they are."""
    import pandas as pd

    from fakirplane.contracts import VALIDATION
    from fakirplane.io.files import read_table

    columns = list(VALIDATION.columns)
    rows = [dict.fromkeys(columns, 1.0) for _ in range(4)]
    for row, flag in zip(rows, ["True", "False", "", "yes"], strict=True):
        row.update(quantity="q", source="s", unit="deg", paper_method_pass=flag)
        row["pass"] = "no" if flag == "yes" else flag
    path = tmp_path / "validation.csv"
    pd.DataFrame(rows, columns=columns).to_csv(path, index=False)
    table = read_table(path, VALIDATION)
    assert str(table["pass"].dtype) == "boolean"
    assert table["paper_method_pass"].tolist() == [True, False, pd.NA, True]
    assert table["pass"].tolist() == [True, False, pd.NA, False]
    assert table["quantity"].tolist() == ["q"] * 4


def catalog_of(*planes_by_grain):
    """A catalog of (grain, [spacings of its fakir planes]) pairs, each with its bottom."""
    entries = []
    for grain, spacings in planes_by_grain:
        entries.append(entry(f"dg{grain}_bottom", grain))
        entries += [entry(f"dg{grain}_S{s}", grain, s) for s in spacings]
    return build_catalog(entries)


def test_the_shown_grain_sizes_are_the_papers_where_the_data_hold_them_else_the_datas():
    paper = catalog_of(*[(g, [14.1421, 7.0711]) for g in PAPER_GRAINS_MM])
    assert shown_grains_mm(paper) == [0.33, 0.75, 1.2]
    assert shown_grain_mm(paper) == 0.75
    # A design of one's own: one grain size that is not the paper's.
    own = catalog_of((0.6, [10.0]))
    assert shown_grains_mm(own) == [0.6] and shown_grain_mm(own) == 0.6
    # Several: the grain size with the most fakir planes; among as many, the middle one.
    assert shown_grain_mm(catalog_of((0.4, [10.0]), (0.9, [10.0, 7.0]), (1.5, []))) == 0.9
    assert shown_grain_mm(catalog_of((0.4, [10.0]), (0.6, [10.0]), (0.9, [10.0]))) == 0.6
    assert shown_grain_mm(catalog_of((0.4, [10.0]), (0.9, [10.0]))) == 0.4
    # Fig. 2: all (at most three), else the smallest, the middle one and the largest.
    five = catalog_of(*[(g, []) for g in (0.2, 0.4, 0.6, 0.8, 1.1)])
    assert shown_grains_mm(five) == [0.2, 0.6, 1.1]
    # The paper's 0.75 without its 0.33 and 1.2: Fig. 4 shows it, Fig. 2 the data's own.
    partial = catalog_of((0.75, [14.1421]), (0.6, [10.0, 7.0]))
    assert shown_grain_mm(partial) == 0.75 and shown_grains_mm(partial) == [0.6, 0.75]


def test_the_paper_is_compared_only_when_asked_or_when_every_dataset_is_of_its_design():
    paper_pair = catalog_of((0.75, [14.1421]))
    assert datasets_are_the_papers(paper_pair)
    # A spacing written to four decimals of 10 sqrt(2) is the paper's; 10 mm is not.
    assert datasets_are_the_papers(catalog_of((0.75, [14.142136])))
    assert not datasets_are_the_papers(catalog_of((0.75, [10.0])))
    # One dataset of another grain size makes the whole set another design.
    mixed = catalog_of((0.75, [14.1421]), (0.6, []))
    assert not datasets_are_the_papers(mixed)
    assert not compares_with_paper(False, False, mixed)
    assert compares_with_paper(True, False, mixed)  # validate: true
    assert compares_with_paper(False, True, mixed)  # a validation file of one's own
    assert compares_with_paper(False, False, paper_pair)


def test_the_few_plane_caveat_is_said_only_where_the_scatter_was_not_estimated():
    one = scatter_caveat({"scatter_estimated": False, "n_planes": 1})
    assert "unknown (1 plane, fewer than 3)" in one and "assumes tau = 0" in one
    assert "(2 planes, fewer than 3)" in scatter_caveat({"scatter_estimated": False, "n_planes": 2})
    assert scatter_caveat({"scatter_estimated": True, "n_planes": 14}) is None
    # A slope given by hand says nothing of its planes: no caveat is made up.
    assert scatter_caveat({"slope": 5.5}) is None
