"""The only loader of raw logs: a dataset folder, a raw-data folder (the catalog), the datasets
table. It reads files and hands validated data to the domain; it computes nothing.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..contracts import DATASETS
from ..domain import (
    EVENTS_FILE,
    METADATA_FILE,
    RUNS_FILE,
    SOURCE_EVENTS,
    SOURCE_TRACES,
    TRACES_DIR,
    Catalog,
    Entry,
    build_catalog,
)
from ..errors import InputError, Problem
from .metadata import parse_metadata, schema_defaults
from .yamlsafe import MAX_METADATA_BYTES

# A real log has tens to hundreds of rows (~20 bytes each); 5 MB is ~250,000 rows, far beyond
# any bench session, and keeps a wrong file from tying up a job for minutes and gigabytes.
MAX_EVENTS_BYTES = 5_000_000
DATASET_ID = re.compile(r"^[A-Za-z0-9_.-]+$")


@dataclass
class Dataset:
    """One validated dataset: its id (folder name), metadata with defaults filled, and events."""

    id: str
    folder: Path
    metadata: dict
    events: Any  # pandas DataFrame: run, event, angle_deg, mass_g, then any extra columns
    sha256: dict[str, str] = field(default_factory=dict)
    # "events" (avalanches.csv) or "traces" (runs.csv and traces/, the events detected)
    source: str = SOURCE_EVENTS
    # The file the event table was read from: avalanches.csv, or the detected table of traces.
    events_path: Path | None = None
    # A traces dataset's detections and run summary (science.detection.detector), when detected
    # here.
    detection: Any = None


def missing_file(path: Path) -> Problem:
    """A dataset folder lacks one of its two files (the same words wherever it is found)."""
    return Problem(
        str(path),
        "missing: every dataset folder needs dataset.yaml and avalanches.csv (or, for a "
        "dataset given as traces, runs.csv and traces/)",
        "add the avalanche log (or the traces), or remove the folder"
        if path.name == EVENTS_FILE
        else f"add its metadata ({path.name}), or remove the folder",
    )


def dataset_source(folder: Path) -> tuple[str | None, list[Problem]]:
    """Whether a dataset folder gives its events as a table or as traces (and the problem when
    it gives both or neither)."""
    events = (folder / EVENTS_FILE).is_file()
    traces = (folder / RUNS_FILE).is_file() or (folder / TRACES_DIR).is_dir()
    if events and traces:
        return None, [
            Problem(
                str(folder),
                f"holds both {EVENTS_FILE} and traces ({RUNS_FILE}, {TRACES_DIR}/)",
                f"keep one: {EVENTS_FILE} for weighed avalanches, or {RUNS_FILE} with "
                f"{TRACES_DIR}/ for balance traces (the pipeline detects their avalanches)",
            )
        ]
    if traces:
        missing = [
            folder / name
            for name, there in (
                (RUNS_FILE, (folder / RUNS_FILE).is_file()),
                (TRACES_DIR, (folder / TRACES_DIR).is_dir()),
            )
            if not there
        ]
        return (None if missing else SOURCE_TRACES), [
            Problem(
                str(path),
                f"missing: a dataset given as traces needs {RUNS_FILE} and {TRACES_DIR}/",
                f"add {path.name} ({RUNS_FILE}: run, pour_mass_g, residual_mass_g, "
                f"residual_angle_deg; {TRACES_DIR}/: run_<n>.csv per run), or remove the folder",
            )
            for path in missing
        ]
    if events:
        return SOURCE_EVENTS, []
    return None, [missing_file(folder / EVENTS_FILE)]


def _read_text(path: Path, problems: list[Problem], limit_bytes: int | None = None):
    if not path.is_file():
        problems.append(missing_file(path))
        return None, None
    raw = path.read_bytes() if limit_bytes is None or path.stat().st_size <= limit_bytes else None
    if raw is None:
        what = (
            "a dataset.yaml is a few hundred"
            if path.name == METADATA_FILE
            else ("an avalanche log is a few kilobytes")
        )
        problems.append(
            Problem(
                str(path),
                f"file is {path.stat().st_size} bytes; {what} (limit {limit_bytes})",
                f"check that the right file was saved as {path.name}",
            )
        )
        return None, None
    try:
        return raw.decode("utf-8"), hashlib.sha256(raw).hexdigest()
    except UnicodeDecodeError as error:
        problems.append(
            Problem(
                str(path),
                "file is not UTF-8 text",
                "save it with UTF-8 encoding",
                line=raw[: error.start].count(b"\n") + 1,
            )
        )
        return None, None


def dataset_id_problems(folder: str | Path) -> list[Problem]:
    """Problems with a folder name as dataset id (letters, digits, _ - . only)."""
    name = Path(folder).name
    if DATASET_ID.match(name) and name not in {".", ".."}:
        return []
    return [
        Problem(
            str(folder),
            f"dataset id '{name}' has characters other than letters, digits, '_', '-' and '.' "
            "(the id is the folder name)",
            "rename the folder using only letters, digits, '_', '-' and '.', "
            "e.g. glass_0.75mm_D2_S7.07",
        )
    ]


def load_dataset(
    folder: str | Path,
    events_file: str | Path | None = None,
    detected: tuple[str, Any] | None = None,
) -> Dataset:
    """Read and check <folder>/dataset.yaml and its events.

    The events are <folder>/avalanches.csv, or for a dataset given as traces either
    ``events_file`` (the event table the workflow detected from them) or ``detected``, the
    text of the event table and the detections (``fakirplane.traces.load_traces_dataset``
    detects them and calls this).

    Raises one InputError with every problem of the files (the CSV is checked even when the
    metadata is broken, with the default balance resolution).
    """
    from .events import check_avalanches  # pandas: not needed to build the catalog

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(
            [
                Problem(
                    str(folder),
                    "dataset folder does not exist",
                    "check the path; a dataset is a folder with dataset.yaml and avalanches.csv",
                )
            ]
        )
    problems = dataset_id_problems(folder.resolve() if folder.name in {"", "."} else folder)
    meta_text, meta_sha = _read_text(folder / METADATA_FILE, problems, MAX_METADATA_BYTES)
    source, source_problems = dataset_source(folder)
    problems += source_problems
    metadata = None
    if meta_text is not None:
        try:
            metadata = parse_metadata(meta_text, str(folder / METADATA_FILE))
        except InputError as error:
            problems += error.problems
    events_path = Path(events_file) if events_file is not None else folder / EVENTS_FILE
    csv_text = csv_sha = None
    if detected is not None:
        # (None, None): only the folder and the metadata are checked.
        csv_text = detected[0]
    elif source == SOURCE_TRACES and events_file is None:
        problems.append(
            Problem(
                str(folder),
                "a dataset given as traces has no event table until its avalanches are detected",
                "run the workflow, or 'python -m fakirplane check' on the folder",
            )
        )
    elif source is not None:
        csv_text, csv_sha = _read_text(events_path, problems, MAX_EVENTS_BYTES)
    events = None
    if csv_text is not None:
        events, csv_problems = check_avalanches(
            csv_text, str(events_path), metadata or schema_defaults()
        )
        problems += csv_problems
    if problems:
        raise InputError(problems, title=f"cannot load dataset {folder}")
    if source == SOURCE_TRACES and events is not None:
        # A dataset given as traces is identified by its raw files, not the detected table.
        from .traces import traces_digest

        csv_sha = traces_digest(folder)
    return Dataset(
        id=folder.name,
        folder=folder,
        metadata=metadata,
        events=events,
        sha256={METADATA_FILE: meta_sha, EVENTS_FILE: csv_sha},
        source=source,
        events_path=events_path,
        detection=detected[1] if detected is not None else None,
    )


def dataset_row(dataset: Dataset) -> dict:
    """The row of one loaded dataset in the datasets table (``contracts.DATASETS``): what it is
    and the SHA-256 of its raw bytes, so the table identifies exactly the logs analysed."""
    m, events = dataset.metadata, dataset.events
    return {
        "dataset": str(dataset.id),
        "grain_diameter_mm": m["grain_diameter_mm"],
        "nail_diameter_mm": m["nail_diameter_mm"],
        "nail_spacing_mm": m["nail_spacing_mm"],
        "material": m["material"],
        "description": m["description"],
        "synthetic": bool(m["synthetic"]),
        "generator": m.get("generator", ""),
        "generator_version": m.get("generator_version", ""),
        "seed": m.get("seed"),
        "n_runs": int(events["run"].nunique()),
        "n_avalanches": int((events["event"] == "avalanche").sum()),
        "dataset_yaml_sha256": dataset.sha256[METADATA_FILE],
        # a traces dataset's: the digest of runs.csv and its traces (io.traces.traces_digest)
        "avalanches_csv_sha256": dataset.sha256[EVENTS_FILE],
    }


def datasets_frame(rows: list[dict]):
    """The datasets table from its rows, in their order."""
    import pandas as pd

    table = pd.DataFrame(rows, columns=list(DATASETS.columns))
    table["seed"] = table["seed"].astype("Int64")
    return table


def datasets_table(folders):
    """The datasets table of these dataset folders, in their order; one InputError with the
    problems of every dataset."""
    rows, problems = [], []
    for folder in folders:
        try:
            rows.append(dataset_row(load_dataset(folder)))
        except InputError as error:
            problems += error.problems
    if problems:
        raise InputError(problems, title="cannot list the datasets")
    return datasets_frame(rows)


def discover(
    raw_data: str | Path,
    include: list[str] | None = None,
    exclude: list[str] | None = None,
    pool_duplicates: bool = False,
) -> Catalog:
    """Find <raw_data>/*/dataset.yaml, validate each, group and link them.

    Raises one InputError listing every problem in every dataset.yaml found.
    """
    root = Path(raw_data)
    problems: list[Problem] = []
    if not root.is_dir():
        raise InputError(
            [
                Problem(
                    str(root),
                    "the raw-data folder does not exist",
                    "create it, or point the 'raw_data' config key at your data "
                    "(snakemake --config raw_data=/path/to/logs)",
                )
            ]
        )
    include = list(include or [])
    exclude = list(exclude or [])
    found = sorted(p.parent for p in root.glob(f"*/{METADATA_FILE}"))
    known = {p.name for p in found}
    for wanted in include + exclude:
        if wanted not in known:
            key = "include" if wanted in include else "exclude"
            problems.append(
                Problem(
                    "config",
                    f"'{key}' names dataset '{wanted}', which is not in {root}",
                    f"remove it from '{key}' or add the folder {root / wanted}",
                )
            )
    entries: dict[str, Entry] = {}
    for folder in found:
        name = folder.name
        if include and name not in include or name in exclude:
            continue
        id_problems = dataset_id_problems(folder)
        if id_problems:
            problems.extend(id_problems)
            continue
        meta_path = folder / METADATA_FILE
        source, source_problems = dataset_source(folder)
        problems.extend(source_problems)
        try:
            metadata = parse_metadata(_read_small(meta_path), str(meta_path))
        except InputError as error:
            problems.extend(error.problems)
            continue
        if source is not None:
            entries[name] = Entry(name, folder, metadata, source)
    if not entries and not problems:
        problems.append(
            Problem(
                str(root),
                f"no dataset found (no {root}/*/{METADATA_FILE})",
                "add one folder per dataset, each with dataset.yaml and avalanches.csv",
            )
        )
    if problems:
        raise InputError(problems, title="cannot build the dataset list")
    return build_catalog(entries.values(), pool_duplicates=pool_duplicates)


def _read_small(path: Path, limit_bytes: int = 1_000_000) -> str:
    size = path.stat().st_size
    if size > limit_bytes:
        raise InputError(
            [
                Problem(
                    str(path),
                    f"file is {size} bytes; a dataset.yaml is a few hundred",
                    "check that the right file was saved as dataset.yaml",
                )
            ]
        )
    return path.read_bytes().decode("utf-8-sig", errors="replace")
