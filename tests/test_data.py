"""Loader, schema, mass balance and thickness inference (fakirplane.io,
science.thickness.weighings)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from fakirplane import bench, resources
from fakirplane.cli import main as cli_main
from fakirplane.contracts import DATASETS, POINTS, QC_MASS_BALANCE
from fakirplane.domain import Entry, build_catalog, is_fakir
from fakirplane.errors import InputError
from fakirplane.io.events import parse_avalanches
from fakirplane.io.logs import Dataset, datasets_table, load_dataset
from fakirplane.io.metadata import parse_metadata
from fakirplane.science.thickness.weighings import (
    mass_balance,
    mass_balance_problems,
    thickness_points,
)

CASES = Path(__file__).parent / "cases" / "loader"

SCHEMA_PATH = str(resources.data_file("dataset.schema.yaml"))
GOOD_YAML = """\
description: "test dataset"
material: glass beads
grain_diameter_mm: 0.75
grain_density_kg_m3: 2500
packing_fraction: 0.6
plane_length_mm: 300
plane_width_mm: 180
nail_diameter_mm: 2.0
nail_spacing_mm: 7.07
"""

# Row i of the CSV text is file line i + 1 (the header is line 1).
GOOD_ROWS = [
    "run,event,angle_deg,mass_g",
    "1,pour,0,150.0",
    "1,avalanche,24.6,31.2",
    "1,avalanche,26.1,22.8",
    "1,residual,,95.7",
    "2,pour,0,100.0",
    "2,avalanche,25.0,20.0",
]


def csv_text(rows: list[str], newline: str = "\n") -> str:
    return newline.join(rows) + newline


def with_row(line: int, row: str, rows: list[str] = GOOD_ROWS) -> list[str]:
    """GOOD_ROWS with file line `line` replaced by `row`."""
    out = list(rows)
    out[line - 1] = row
    return out


def csv_problems(text: str, metadata: dict | None = None):
    with pytest.raises(InputError) as info:
        parse_avalanches(text, "raw/x/avalanches.csv", metadata or {})
    return info.value.problems


def yaml_problems(text: str):
    with pytest.raises(InputError) as info:
        parse_metadata(text, "raw/x/dataset.yaml")
    return info.value.problems


def find(problems, *words, line="any", column="any", key="any"):
    """The one problem whose message holds every word; checks it names file, line and a fix,
    and the CSV column or the YAML key it is about."""
    hits = [p for p in problems if all(w.lower() in p.message.lower() for w in words)]
    assert len(hits) == 1, f"expected one problem with {words}, got:\n" + "\n".join(
        p.render() for p in problems
    )
    p = hits[0]
    assert p.file.startswith("raw/x/")
    assert p.fix, p.render()
    if line != "any":
        assert p.line == line, p.render()
    if column != "any":
        assert p.column == column, p.render()
    if key != "any":
        assert p.key == key and p.column is None, p.render()
        assert f"key '{key}'" in p.render() and "column" not in p.render(), p.render()
    return p


def make_folder(root: Path, name: str, yaml_text: str = GOOD_YAML, csv: str | bytes | None = None):
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "dataset.yaml").write_text(yaml_text, encoding="utf-8")
    body = csv_text(GOOD_ROWS) if csv is None else csv
    if isinstance(body, bytes):
        (folder / "avalanches.csv").write_bytes(body)
    else:
        (folder / "avalanches.csv").write_text(body, encoding="utf-8")
    return folder


def events_dataset(rows: list[str], **meta) -> Dataset:
    metadata = parse_metadata(GOOD_YAML, "dataset.yaml")
    metadata.update(meta)
    events = parse_avalanches(csv_text(rows), "avalanches.csv", metadata)
    return Dataset("x", Path("x"), metadata, events, {})


# ---------------------------------------------------------------------------------------------
# dataset.yaml
# ---------------------------------------------------------------------------------------------


def test_metadata_defaults_filled_and_types():
    meta = parse_metadata(
        GOOD_YAML.replace("nail_diameter_mm: 2.0\n", "").replace("nail_spacing_mm: 7.07\n", ""),
        "dataset.yaml",
    )
    # Not stated: no default stands in for it (the likelihood estimates it from the logs).
    assert meta["packing_fraction_sd"] is None
    assert meta["balance_resolution_g"] == 0.1
    assert meta["angle_resolution_deg"] == 0.1
    assert meta["nail_diameter_mm"] is None and meta["nail_spacing_mm"] is None
    assert meta["synthetic"] is False
    assert isinstance(meta["grain_density_kg_m3"], float)
    assert not is_fakir(meta)
    assert is_fakir(parse_metadata(GOOD_YAML, "dataset.yaml"))


def test_metadata_missing_required_key():
    text = GOOD_YAML.replace("packing_fraction: 0.6\n", "")
    p = find(yaml_problems(text), "packing_fraction", "missing", key="packing_fraction")
    assert "packing_fraction:" in p.fix


def test_metadata_unknown_key_did_you_mean():
    text = GOOD_YAML + "grain_diamter_sd_mm: 0.07\n"
    p = find(yaml_problems(text), "unknown key", line=10, key="grain_diamter_sd_mm")
    assert "grain_diameter_sd_mm" in p.fix


@pytest.mark.parametrize(
    "key, value, line",
    [
        ("packing_fraction", "0.8", 5),
        ("packing_fraction", "0.3", 5),
        ("grain_diameter_mm", "750", 3),  # micrometres written as mm
        ("grain_density_kg_m3", "2.5", 4),  # g/cm^3 written as kg/m^3
        ("plane_width_mm", "0", 7),
    ],
)
def test_metadata_out_of_physical_range(key, value, line):
    text = "\n".join(
        f"{key}: {value}" if ln.startswith(f"{key}:") else ln for ln in GOOD_YAML.splitlines()
    )
    p = find(yaml_problems(text), key, "physical range", line=line, key=key)
    assert "unit" in p.fix


def test_metadata_nan_is_refused():
    text = GOOD_YAML.replace("packing_fraction: 0.6", "packing_fraction: .nan")
    find(yaml_problems(text), "packing_fraction", "finite", line=5)


def test_metadata_spacing_not_larger_than_diameter():
    text = GOOD_YAML.replace("nail_spacing_mm: 7.07", "nail_spacing_mm: 2.0")
    p = find(yaml_problems(text), "not larger", line=9, key="nail_spacing_mm")
    assert "centre-to-centre" in p.fix


@pytest.mark.parametrize(
    "drop, given, line",
    [("nail_spacing_mm", "nail_diameter_mm", 8), ("nail_diameter_mm", "nail_spacing_mm", 8)],
)
def test_metadata_nails_need_both_diameter_and_spacing(drop, given, line):
    text = "\n".join(ln for ln in GOOD_YAML.splitlines() if not ln.startswith(drop)) + "\n"
    p = find(yaml_problems(text), f"'{given}' is given", line=line, key=given)
    assert drop in p.fix


def test_metadata_null_nails_is_a_plane_without_nails():
    text = GOOD_YAML.replace("2.0", "null").replace("7.07", "null")
    assert not is_fakir(parse_metadata(text, "dataset.yaml"))


def test_metadata_synthetic_requires_generator_version_and_seed():
    problems = yaml_problems(GOOD_YAML + "synthetic: true\ngenerator: fakirplane.bench\n")
    for key in ("generator_version", "seed"):
        p = find(problems, f"'{key}' is missing")
        assert "synthetic" in p.message
    assert not [p for p in problems if "'generator'" in p.message]


def test_metadata_unquoted_version_gets_quote_fix():
    text = GOOD_YAML + "synthetic: true\ngenerator: b\ngenerator_version: 0.1\nseed: 1\n"
    p = find(yaml_problems(text), "generator_version", "must be a string", line=12)
    assert 'generator_version: "0.1"' in p.fix


def test_metadata_number_written_with_unit():
    text = GOOD_YAML.replace("grain_diameter_mm: 0.75", "grain_diameter_mm: 0.75 mm")
    p = find(yaml_problems(text), "must be a number", line=3, key="grain_diameter_mm")
    assert "without quotes or unit" in p.fix


def test_metadata_reports_all_problems_at_once():
    text = GOOD_YAML.replace("0.6", "0.9").replace("material: glass beads\n", "") + "colour: red\n"
    problems = yaml_problems(text)
    assert len(problems) == 3
    find(problems, "material", "missing")
    find(problems, "packing_fraction", "range")
    find(problems, "unknown key 'colour'")


def test_metadata_anchor_and_alias_refused():
    text = GOOD_YAML + "notes: &a hello\nsource: *a\n"
    problems = yaml_problems(text)
    find(problems, "anchor", line=10)
    find(problems, "alias", line=11)


def test_metadata_yaml_bomb_refused_without_expansion():
    bomb = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n'
    for level in "bcdefghij":
        prev = chr(ord(level) - 1)
        bomb += f"{level}: &{level} [" + ",".join([f"*{prev}"] * 9) + "]\n"
    problems = yaml_problems(bomb)
    assert any("anchor" in p.message for p in problems)


def test_metadata_deep_nesting_refused():
    find(yaml_problems("notes: " + "[" * 100_000 + "]" * 100_000 + "\n"), "nested more than")


def test_metadata_oversized_file_refused():
    text = GOOD_YAML + "notes: '" + "x" * 1_100_000 + "'\n"
    p = find(yaml_problems(text), "bytes")
    assert "dataset.yaml" in p.fix


def test_metadata_too_many_lines_refused():
    find(yaml_problems(GOOD_YAML + "# padding\n" * 5000), "lines")


def test_metadata_syntax_error_has_line():
    text = GOOD_YAML.replace("material: glass beads", "material: [glass beads")
    find(yaml_problems(text), "not valid YAML")


def test_metadata_duplicate_key():
    find(yaml_problems(GOOD_YAML + "packing_fraction: 0.61\n"), "appears twice", line=10)


def test_metadata_empty_file():
    find(yaml_problems(""), "empty")


def test_metadata_top_level_not_mapping():
    find(yaml_problems("- a\n- b\n"), "not a mapping", line=1)


def test_metadata_date_and_provenance_accepted():
    meta = parse_metadata(GOOD_YAML + "date: 2012-03-01\noperator: J. B.\n", "dataset.yaml")
    assert meta["date"] == "2012-03-01"


def test_schema_accepted_by_snakemake_validate():
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate

    good = yaml.safe_load(GOOD_YAML)
    validate(good, SCHEMA_PATH)  # fills defaults like the loader does
    assert good["balance_resolution_g"] == 0.1
    with pytest.raises(WorkflowError):
        validate({**yaml.safe_load(GOOD_YAML), "packing_fraction": 0.9}, SCHEMA_PATH)
    with pytest.raises(WorkflowError):
        validate({**yaml.safe_load(GOOD_YAML), "synthetic": True}, SCHEMA_PATH)


# ---------------------------------------------------------------------------------------------
# avalanches.csv
# ---------------------------------------------------------------------------------------------


def test_good_csv_parses_in_file_order():
    events = parse_avalanches(csv_text(GOOD_ROWS), "avalanches.csv", {})
    assert list(events.columns) == ["run", "event", "angle_deg", "mass_g"]
    assert events.event.tolist() == [
        "pour",
        "avalanche",
        "avalanche",
        "residual",
        "pour",
        "avalanche",
    ]
    assert events.run.tolist() == [1, 1, 1, 1, 2, 2]
    assert math.isnan(events.angle_deg[3])
    assert events.mass_g[1] == 31.2


def test_crlf_and_bom_accepted(tmp_path):
    body = ("\ufeff" + csv_text(GOOD_ROWS, newline="\r\n")).encode("utf-8")
    yaml_bytes = ("\ufeff" + GOOD_YAML.replace("\n", "\r\n")).encode("utf-8")
    folder = make_folder(tmp_path, "crlf", csv=body)
    (folder / "dataset.yaml").write_bytes(yaml_bytes)
    ds = load_dataset(folder)
    plain = parse_avalanches(csv_text(GOOD_ROWS), "avalanches.csv", {})
    pd.testing.assert_frame_equal(ds.events, plain)
    assert ds.metadata["grain_diameter_mm"] == 0.75


def test_extra_column_carried_to_points():
    rows = [r + ",note" if i == 0 else r + f",n{i}" for i, r in enumerate(GOOD_ROWS)]
    rows = [r.replace("run,", "label,run,", 1) if i == 0 else "L," + r for i, r in enumerate(rows)]
    ds = events_dataset(rows)
    assert list(ds.events.columns) == ["run", "event", "angle_deg", "mass_g", "label", "note"]
    points = thickness_points(ds)
    assert list(points.columns) == [*POINTS.columns, "label", "note"]
    # avalanche 2 of run 1 is file line 4 -> note "n3"; start and stop both carry it
    row = points[(points.run == 1) & (points.avalanche == 2)]
    assert row.note.tolist() == ["n3", "n3"]


def test_empty_file():
    find(csv_problems(""), "empty", line=1)
    find(csv_problems("\n\n"), "empty", line=1)


def test_header_only():
    p = find(csv_problems("run,event,angle_deg,mass_g\n"), "no data rows", line=1)
    assert "pour" in p.fix


def test_missing_column_did_you_mean():
    rows = with_row(1, "run,event,angle,mass_g")
    p = find(csv_problems(csv_text(rows)), "'angle_deg' is missing", line=1, column="angle_deg")
    assert "rename column 'angle'" in p.fix


def test_duplicate_header_name():
    rows = [r + ",x" for r in GOOD_ROWS]
    rows[0] = "run,event,angle_deg,mass_g,run"
    find(csv_problems(csv_text(rows)), "appears twice", line=1, column="run")


def test_semicolon_separated_file():
    rows = [r.replace(",", ";") for r in GOOD_ROWS]
    p = find(csv_problems(csv_text(rows)), "separated by ';'", line=1)
    assert "comma" in p.fix


def test_non_numeric_value():
    p = find(
        csv_problems(csv_text(with_row(3, "1,avalanche,24.6,abc"))),
        "not a number",
        line=3,
        column="mass_g",
    )
    assert "12.5" in p.fix


@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "-Infinity"])
def test_nan_and_inf(value):
    rows = with_row(3, f"1,avalanche,{value},31.2")
    find(csv_problems(csv_text(rows)), "finite", line=3, column="angle_deg")


def test_empty_numeric_cell():
    find(csv_problems(csv_text(with_row(3, "1,avalanche,24.6,"))), "empty", line=3, column="mass_g")


def test_thousands_separator_quoted():
    rows = with_row(2, '1,pour,0,"1,234.5"')
    p = find(csv_problems(csv_text(rows)), "thousands separator", line=2, column="mass_g")
    assert "1234.5" in p.fix


def test_decimal_comma_quoted():
    rows = with_row(3, '1,avalanche,"24,6",31.2')
    p = find(csv_problems(csv_text(rows)), "decimal comma", line=3, column="angle_deg")
    assert "24.6" in p.fix


def test_decimal_comma_unquoted_splits_fields():
    rows = with_row(3, "1,avalanche,24,6,31.2")
    p = find(csv_problems(csv_text(rows)), "5 fields", line=3)
    assert "decimal point" in p.fix


def test_negative_mass():
    find(
        csv_problems(csv_text(with_row(3, "1,avalanche,24.6,-31.2"))),
        "negative",
        line=3,
        column="mass_g",
    )


def test_unknown_event_did_you_mean():
    p = find(
        csv_problems(csv_text(with_row(3, "1,avalance,24.6,31.2"))),
        "unknown event",
        line=3,
        column="event",
    )
    assert "'avalanche'" in p.fix


def test_run_without_pour():
    rows = GOOD_ROWS[:5] + GOOD_ROWS[6:]  # run 2 loses its pour (file line 6)
    p = find(csv_problems(csv_text(rows)), "run 2 has no pour", line=6, column="event")
    assert "first row" in p.fix


def test_run_with_two_pours():
    rows = GOOD_ROWS[:3] + ["1,pour,0,50.0"] + GOOD_ROWS[3:]
    find(csv_problems(csv_text(rows)), "second pour", line=4, column="event")


def test_pour_not_first_in_run():
    rows = [GOOD_ROWS[0], GOOD_ROWS[2], GOOD_ROWS[1], *GOOD_ROWS[3:]]
    p = find(csv_problems(csv_text(rows)), "not its first row", line=3, column="event")
    assert "top of the run" in p.fix


def test_pour_with_nonzero_angle():
    p = find(
        csv_problems(csv_text(with_row(2, "1,pour,3.0,150.0"))),
        "pour at angle",
        line=2,
        column="angle_deg",
    )
    assert "0" in p.fix


def test_event_after_residual():
    rows = GOOD_ROWS[:5] + ["1,avalanche,27.0,5.0"] + GOOD_ROWS[5:]
    find(csv_problems(csv_text(rows)), "after the residual", line=6, column="event")


def test_decreasing_avalanche_angles():
    rows = with_row(4, "1,avalanche,23.9,22.8")
    p = find(csv_problems(csv_text(rows)), "below the previous", line=4, column="angle_deg")
    assert "never decrease" in p.fix


@pytest.mark.parametrize("angle", ["90", "95.5", "-1"])
def test_angle_outside_range(angle):
    rows = with_row(7, f"2,avalanche,{angle},20.0")
    find(csv_problems(csv_text(rows)), "outside [0, 90)", line=7, column="angle_deg")


def test_angles_in_radians():
    rows = [
        GOOD_ROWS[0],
        "1,pour,0,150",
        "1,avalanche,0.43,31.2",
        "1,avalanche,0.46,22.8",
        "2,pour,0,100",
        "2,avalanche,0.44,20",
    ]
    p = find(csv_problems(csv_text(rows)), "radians", line=3, column="angle_deg")
    assert "degrees" in p.fix


def test_outflow_above_poured_beyond_resolution():
    # 3 weighings (pour + 2 avalanches) x 0.1 g = 0.3 g allowed; 100.4 g out of 100 g is too much
    rows = [GOOD_ROWS[0], "1,pour,0,100.0", "1,avalanche,25.0,60.0", "1,avalanche,26.0,40.4"]
    p = find(
        csv_problems(csv_text(rows), {"balance_resolution_g": 0.1}),
        "exceeds the poured",
        line=4,
        column="mass_g",
    )
    assert "3 weighings x 0.1 g" in p.message
    # within the resolution bound it is accepted
    ok = [GOOD_ROWS[0], "1,pour,0,100.0", "1,avalanche,25.0,60.0", "1,avalanche,26.0,40.2"]
    assert len(parse_avalanches(csv_text(ok), "a.csv", {"balance_resolution_g": 0.1})) == 3


def test_truncated_last_line():
    text = csv_text(GOOD_ROWS[:-1]) + "2,avalanche,25.0"  # no mass, no newline
    p = find(csv_problems(text), "cut off", line=7)
    assert "last line" in p.fix


def test_short_line_in_the_middle():
    find(csv_problems(csv_text(with_row(3, "1,avalanche,24.6"))), "3 fields", line=3)


def test_interleaved_runs():
    rows = GOOD_ROWS[:4] + GOOD_ROWS[5:] + ["1,avalanche,27.0,5.0"]
    find(csv_problems(csv_text(rows)), "continues here", line=7, column="run")


def test_run_must_be_whole_number():
    find(
        csv_problems(csv_text(with_row(7, "2.5,avalanche,25.0,20.0"))),
        "whole number",
        line=7,
        column="run",
    )


def test_csv_reports_all_problems_at_once():
    rows = with_row(3, "1,avalanche,abc,-1")
    rows = with_row(7, "2,slide,25.0,20.0", rows)
    problems = csv_problems(csv_text(rows))
    assert {(p.line, p.column) for p in problems} == {(3, "angle_deg"), (3, "mass_g"), (7, "event")}


# ---------------------------------------------------------------------------------------------
# folders, ids, duplicates, command line
# ---------------------------------------------------------------------------------------------


def test_load_dataset_committed_case():
    ds = load_dataset(CASES / "valid_fakir")
    assert ds.id == "valid_fakir"
    assert is_fakir(ds.metadata)
    assert set(ds.sha256) == {"dataset.yaml", "avalanches.csv"}
    assert all(len(h) == 64 for h in ds.sha256.values())
    assert len(thickness_points(ds)) == 2 * (ds.events.event == "avalanche").sum()


def test_load_dataset_committed_malformed_case():
    with pytest.raises(InputError) as info:
        load_dataset(CASES / "malformed")
    # a YAML file's problems name its key, a table's its column
    found = {(Path(p.file).name, p.line, p.key or p.column) for p in info.value.problems}
    assert all(p.key is None for p in info.value.problems if p.file.endswith(".csv"))
    assert all(p.column is None for p in info.value.problems if p.file.endswith(".yaml"))
    assert found == {
        ("dataset.yaml", 3, "grain_diameter_mm"),
        ("dataset.yaml", 9, "nail_spacing_mm"),
        ("dataset.yaml", 10, "generator"),
        ("dataset.yaml", 10, "generator_version"),
        ("dataset.yaml", 10, "seed"),
        ("dataset.yaml", 11, "grain_diamter_sd_mm"),
        ("avalanches.csv", 2, "angle_deg"),
        ("avalanches.csv", 3, "mass_g"),
        ("avalanches.csv", 4, "mass_g"),
        ("avalanches.csv", 4, "angle_deg"),
        ("avalanches.csv", 5, "event"),
        ("avalanches.csv", 7, "mass_g"),
        ("avalanches.csv", 7, "event"),
        ("avalanches.csv", 8, "event"),
    }
    assert all(p.fix for p in info.value.problems)
    text = str(info.value)
    assert "did you mean 'grain_diameter_sd_mm'" in text and "did you mean 'avalanche'" in text


def test_load_dataset_reports_both_files(tmp_path):
    folder = make_folder(
        tmp_path,
        "both",
        GOOD_YAML.replace("0.6", "0.9"),
        csv_text(with_row(3, "1,avalanche,24.6,-3")),
    )
    with pytest.raises(InputError) as info:
        load_dataset(folder)
    files = sorted(Path(p.file).name for p in info.value.problems)
    assert files == ["avalanches.csv", "dataset.yaml"]


def test_load_dataset_missing_file_and_bad_encoding(tmp_path):
    folder = make_folder(tmp_path, "enc", csv=b"run,event,angle_deg,mass_g\n1,pour,0,1\xe9\n")
    (folder / "dataset.yaml").unlink()
    with pytest.raises(InputError) as info:
        load_dataset(folder)
    by_name = {Path(p.file).name: p for p in info.value.problems}
    assert "missing" in by_name["dataset.yaml"].message
    assert "UTF-8" in by_name["avalanches.csv"].message and by_name["avalanches.csv"].line == 2


@pytest.mark.parametrize("name", ["bad id", "glass#1", "é"])
def test_dataset_id_characters(tmp_path, name):
    folder = make_folder(tmp_path, name)
    with pytest.raises(InputError) as info:
        load_dataset(folder)
    (p,) = info.value.problems
    assert "dataset id" in p.message and "rename" in p.fix


def test_duplicate_datasets(tmp_path):
    a = load_dataset(make_folder(tmp_path, "a"))
    b = load_dataset(make_folder(tmp_path, "b"))
    other = load_dataset(make_folder(tmp_path, "c", GOOD_YAML.replace("7.07", "14.14")))
    bottom_yaml = GOOD_YAML.replace("nail_diameter_mm: 2.0\n", "").replace(
        "nail_spacing_mm: 7.07\n", ""
    )
    bottom = load_dataset(make_folder(tmp_path, "d", bottom_yaml))

    def entries(*datasets):
        return [Entry(d.id, d.folder, d.metadata) for d in datasets]

    with pytest.raises(InputError) as info:
        build_catalog(entries(a, b, other, bottom))
    (p,) = info.value.problems
    assert "2 datasets share" in p.message and "pool_duplicates" in p.fix
    assert str(a.folder / "dataset.yaml") in p.file and str(b.folder / "dataset.yaml") in p.file
    pooled = build_catalog(entries(a, b, other, bottom), pool_duplicates=True)
    assert pooled.groups["a+b"] == ["a", "b"] and pooled.reference["a+b"] == "d"
    build_catalog(entries(a, other, bottom))
    same_id = Dataset("a", tmp_path / "elsewhere" / "a", other.metadata, other.events)
    with pytest.raises(InputError, match="also used by"):
        build_catalog(entries(a, same_id, bottom), pool_duplicates=True)


def test_datasets_table(tmp_path):
    a = make_folder(tmp_path, "a")
    b = make_folder(
        tmp_path,
        "b",
        GOOD_YAML.replace("nail_diameter_mm: 2.0\n", "").replace("nail_spacing_mm: 7.07\n", "")
        + "synthetic: true\ngenerator: g\ngenerator_version: "
        '"1"\nseed: 7\n',
    )
    folders = [b, a]
    table = datasets_table(folders)
    assert list(table.columns) == list(DATASETS.columns)
    assert table.dataset.tolist() == ["b", "a"]
    assert table.n_runs.tolist() == [2, 2] and table.n_avalanches.tolist() == [3, 3]
    assert table.synthetic.tolist() == [True, False]
    assert table.seed[0] == 7 and pd.isna(table.seed[1]) and pd.isna(table.nail_spacing_mm[0])
    assert table.avalanches_csv_sha256[1] == load_dataset(a).sha256["avalanches.csv"]
    (a / "avalanches.csv").write_text("")
    with pytest.raises(InputError, match="empty"):
        datasets_table([a])


def test_command_line_exit_codes(tmp_path, capsys):
    fakir = make_folder(tmp_path / "raw", "fakir")
    assert cli_main(["check", str(fakir)]) == 1
    assert "ok: fakir" in capsys.readouterr().out  # its logs are fine, but it has no reference
    bottom_yaml = GOOD_YAML.replace("nail_diameter_mm: 2.0\n", "").replace(
        "nail_spacing_mm: 7.07\n", ""
    )
    make_folder(tmp_path / "raw", "bottom", bottom_yaml)
    assert cli_main(["check", str(tmp_path / "raw")]) == 0
    out = capsys.readouterr().out
    assert "ok: fakir" in out and "ok: bottom" in out
    bad = make_folder(tmp_path, "bad", csv=csv_text(with_row(3, "1,avalanche,24.6,-3")))
    assert cli_main(["check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "negative" in err and "line 3" in err and "Traceback" not in err


# ---------------------------------------------------------------------------------------------
# mass balance
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "residual, status",
    [("96.0", "ok"), ("94.0", "warning"), ("80.0", "error"), ("102.0", "warning")],
)
def test_mass_balance_status(residual, status):
    rows = with_row(5, f"1,residual,,{residual}")
    qc = mass_balance(events_dataset(rows), warn_fraction=0.01, error_fraction=0.05)
    assert list(qc.columns) == list(QC_MASS_BALANCE)
    row = qc.iloc[0]
    assert row.status == status
    assert row.closure_fraction == pytest.approx((54.0 + float(residual) - 150.0) / 150.0)
    assert qc.iloc[1].status == "no_residual" and math.isnan(qc.iloc[1].closure_fraction)
    problems = mass_balance_problems(events_dataset(rows), qc)
    assert len(problems) == (status == "error")


def test_mass_balance_rejects_bad_limits():
    with pytest.raises(ValueError):
        mass_balance(events_dataset(GOOD_ROWS), warn_fraction=0.1, error_fraction=0.05)


# ---------------------------------------------------------------------------------------------
# thickness
# ---------------------------------------------------------------------------------------------


def test_thickness_formula_by_hand():
    ds = events_dataset(GOOD_ROWS, packing_fraction_sd=0.02)
    pts = thickness_points(ds)
    assert list(pts.columns) == list(POINTS.columns)
    assert pts.curve.tolist() == ["start", "stop"] * 3
    # rho phi L l = 2500 kg/m^3 * 0.6 * 0.3 m * 0.18 m = 81 kg/m, so h_mm = M_g / 81
    # run 1 (residual 95.7 g): masses counted up from the residual, the outflows scaled by
    # c = (150 - 95.7) / 54 so that they and the residual add up to the pour (the closure
    # deficit of 0.3 g spread over them in proportion)
    c = (150.0 - 95.7) / (31.2 + 22.8)
    run1 = pts[pts.run == 1]
    assert run1.h_mm.tolist() == pytest.approx(
        [150.0 / 81, (95.7 + c * 22.8) / 81, (95.7 + c * 22.8) / 81, 95.7 / 81], rel=1e-12
    )
    # run 2 (no residual): counted down from the 100 g pour, uncorrected (closure unknown)
    run2 = pts[pts.run == 2]
    assert run2.h_mm.tolist() == pytest.approx([100 / 81, 80 / 81])
    assert run1.angle_deg.tolist() == [24.6, 24.6, 26.1, 26.1]
    assert pts.h_over_d.to_numpy() == pytest.approx(pts.h_mm.to_numpy() / 0.75)
    # uncertainty: weighings of sd 0.1/sqrt(12) g propagated linearly, plus 0.02/0.6 relative,
    # in quadrature; the relative part is the run's shared term.
    q = 0.1 / math.sqrt(12) / 81
    rel = 0.02 / 0.6
    assert pts.h_rel_sd_run.to_numpy() == pytest.approx(np.full(len(pts), rel))
    stop_last = run1.iloc[-1]  # the residual alone
    assert stop_last.h_sd_mm == pytest.approx(math.hypot(q, rel * 95.7 / 81))
    start_first = run1.iloc[0]  # the pour alone: the corrected outflows add up to it
    assert start_first.h_sd_mm == pytest.approx(math.hypot(q, rel * 150.0 / 81))
    # after avalanche 1: R + c m_2 = R (1 - w) + P w with w = m_2 / (m_1 + m_2); the residual,
    # the pour and both outflows enter
    w = 22.8 / 54.0
    var = (1 - w) ** 2 + w**2 + c**2 * ((1 - w) ** 2 + w**2)
    middle = run1.iloc[1]
    assert middle.h_sd_mm == pytest.approx(math.hypot(q * math.sqrt(var), rel * middle.h_mm))
    # Not stated and not estimated: the run's shared part is unknown, h_sd the balance's alone;
    # with an estimate given it enters as a stated value would.
    unstated = events_dataset(GOOD_ROWS)
    bare = thickness_points(unstated)
    assert bare.h_rel_sd_run.isna().all()
    assert bare.iloc[-1].h_sd_mm == pytest.approx(q * math.sqrt(2))
    assert thickness_points(unstated, rel).h_sd_mm.tolist() == pytest.approx(pts.h_sd_mm.tolist())
    stop_run2 = run2.iloc[1]  # pour and one avalanche: two weighings
    assert stop_run2.h_sd_mm == pytest.approx(math.hypot(q * math.sqrt(2), rel * 80 / 81))
    assert pts.h_over_d_sd.to_numpy() == pytest.approx(pts.h_sd_mm.to_numpy() / 0.75)


def test_stop_of_one_avalanche_is_start_of_the_next():
    pts = thickness_points(events_dataset(GOOD_ROWS))
    run1 = pts[pts.run == 1]
    stops = run1[run1.curve == "stop"].h_mm.to_numpy()
    starts = run1[run1.curve == "start"].h_mm.to_numpy()
    assert stops[:-1] == pytest.approx(starts[1:])


def test_spill_is_spread_over_the_outflows_when_counted_from_the_residual():
    # True outflows of one run; 5 % of each is spilled beside the box and never weighed.
    poured, spill = 200.0, 0.05
    true_out = np.array([40.0, 30.0, 25.0, 20.0, 15.0])
    residual = poured - true_out.sum()  # 70 g stays on the plane, weighed exactly
    true_after = poured - np.cumsum(true_out)
    rows = ["run,event,angle_deg,mass_g", f"1,pour,0,{poured}"]
    rows += [f"1,avalanche,{24 + k},{(1 - spill) * m:.4f}" for k, m in enumerate(true_out)]
    up = thickness_points(events_dataset([*rows, f"1,residual,,{residual}"]))
    down = thickness_points(events_dataset(rows))
    per_g = 1 / 81.0
    truth = true_after * per_g
    err_up = up[up.curve == "stop"].h_mm.to_numpy() / truth - 1
    err_down = down[down.curve == "stop"].h_mm.to_numpy() / truth - 1
    # the closure deficit, spread over the outflows in proportion, removes an even spill
    # exactly (to the 4 decimals of the logged masses), thick layers included
    assert np.all(np.abs(err_up) < 1e-5)
    starts = up[up.curve == "start"].h_mm.to_numpy()
    assert starts[0] == pytest.approx(poured * per_g, rel=1e-12)
    # counted down from the pour (no residual, no closure) every loss accumulates: the error
    # grows as h shrinks, beyond the spill fraction at the thin end
    assert err_down[-1] > spill
    assert np.all(np.diff(err_down) > 0)


def test_spill_correction_removes_the_bias_on_bench_data():
    """On virtual-bench logs (0.3-0.8 % of each outflow spilled, at random) the thickness is no
    longer low: the mean error against the bench's true thickness is below 0.03 %, where
    counting up from the residual alone leaves it 0.3 % low.  The true packing fraction of each
    run (which the analysis cannot know) is divided out, so that only the masses are compared."""
    curves = {
        "start": {"theta1_deg": 25.4, "theta2_deg": 46.9, "lambda_mm": 0.71},
        "stop": {"theta1_deg": 22.7, "theta2_deg": 46.3, "lambda_mm": 0.79},
    }
    errors = []
    for seed in range(4):
        meta, events, truth = bench.simulate_dataset({"grain_diameter_mm": 0.75, **curves}, seed)
        md = parse_metadata(bench.format_metadata(meta), "dataset.yaml")
        ev = parse_avalanches(bench.format_events(events, meta), "avalanches.csv", md)
        pts = thickness_points(Dataset("bench", Path("."), md, ev))
        true = pd.DataFrame(truth["avalanches"]["rows"], columns=truth["avalanches"]["columns"])
        phi = {r["run"]: r["packing_fraction"] for r in truth["runs"]}
        for curve, column in (("start", "h_before_mm"), ("stop", "h_after_mm")):
            merged = pts[pts.curve == curve].merge(true, on=["run", "avalanche"])
            merged = merged[merged[column] > 0]
            nominal_over_true = md["packing_fraction"] / merged["run"].map(phi)
            errors.append(merged["h_mm"] * nominal_over_true / merged[column] - 1)
    error = pd.concat(errors)
    assert len(error) > 500
    assert abs(error.mean()) < 3e-4, error.mean()
    # what is left is the spread of the spill fraction between avalanches, never its mean
    assert error.abs().max() < 0.005


def test_run_without_avalanche_gives_no_points():
    rows = [*GOOD_ROWS, "3,pour,0,50.0"]
    pts = thickness_points(events_dataset(rows))
    assert 3 not in pts.run.tolist()
    assert len(pts) == 6
