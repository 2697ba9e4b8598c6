"""Dataset discovery: which datasets exist, which plane each is, and which fit each fakir plane
is referred to.  The workflow builds its job graph from this, so it runs at parse time and must
answer quickly (it reads only the small dataset.yaml files).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .data import dataset_id_problems, parse_metadata
from .errors import InputError, Problem

METADATA_FILE = "dataset.yaml"
EVENTS_FILE = "avalanches.csv"
GRAIN_RTOL = 1e-6


@dataclass(frozen=True)
class Entry:
    id: str
    folder: Path
    metadata: dict

    @property
    def grain_diameter_mm(self) -> float:
        return float(self.metadata["grain_diameter_mm"])

    @property
    def is_fakir(self) -> bool:
        return self.metadata.get("nail_spacing_mm") is not None

    @property
    def plane_key(self) -> tuple:
        m = self.metadata
        if not self.is_fakir:
            return ("bottom",)
        return (round(float(m["nail_diameter_mm"]), 9), round(float(m["nail_spacing_mm"]), 9))


@dataclass
class Catalog:
    """Datasets grouped into fit units ("groups": one dataset, or several pooled)."""

    entries: dict[str, Entry]
    groups: dict[str, list[str]] = field(default_factory=dict)
    reference: dict[str, str] = field(default_factory=dict)  # fakir group -> bottom group

    def group_entry(self, group: str) -> Entry:
        return self.entries[self.groups[group][0]]

    def bottom_groups(self) -> list[str]:
        return [g for g in self.groups if not self.group_entry(g).is_fakir]

    def fakir_groups(self) -> list[str]:
        return [g for g in self.groups if self.group_entry(g).is_fakir]

    def groups_with_grain(self, grain_diameter_mm: float) -> list[str]:
        return [
            g
            for g in self.groups
            if _same_grain(self.group_entry(g).grain_diameter_mm, grain_diameter_mm)
        ]

    def group_of(self, dataset_id: str) -> str:
        for group, members in self.groups.items():
            if dataset_id in members:
                return group
        raise KeyError(dataset_id)


def _same_grain(a: float, b: float) -> bool:
    return abs(a - b) <= GRAIN_RTOL * max(abs(a), abs(b))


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
        if not (folder / EVENTS_FILE).is_file():
            problems.append(
                Problem(
                    str(folder / EVENTS_FILE),
                    "missing: every dataset folder needs dataset.yaml and avalanches.csv",
                    "add the avalanche log, or remove the folder",
                )
            )
        try:
            metadata = parse_metadata(_read_small(meta_path), str(meta_path))
        except InputError as error:
            problems.extend(error.problems)
            continue
        entries[name] = Entry(name, folder, metadata)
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
    catalog = Catalog(entries)
    _group(catalog, pool_duplicates)
    _link_references(catalog)
    return catalog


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


def _group(catalog: Catalog, pool_duplicates: bool) -> None:
    by_key: dict[tuple, list[str]] = {}
    for entry in catalog.entries.values():
        key = None
        for existing in by_key:
            if existing[1] == entry.plane_key and _same_grain(existing[0], entry.grain_diameter_mm):
                key = existing
                break
        by_key.setdefault(key or (entry.grain_diameter_mm, entry.plane_key), []).append(entry.id)
    problems = []
    for (grain, plane), ids in by_key.items():
        ids = sorted(ids)
        if len(ids) > 1 and not pool_duplicates:
            plane_text = (
                "no nails" if plane == ("bottom",) else f"D={plane[0]} mm, spacing={plane[1]} mm"
            )
            problems.append(
                Problem(
                    ", ".join(str(catalog.entries[i].folder / METADATA_FILE) for i in ids),
                    f"{len(ids)} datasets share grain_diameter_mm={grain} and plane ({plane_text})",
                    "set 'pool_duplicates: true' in config to fit them together, or exclude all "
                    "but one with 'exclude'",
                )
            )
        catalog.groups["+".join(ids)] = ids
    if problems:
        raise InputError(problems, title="duplicate datasets")
    catalog.groups = dict(sorted(catalog.groups.items()))


def _link_references(catalog: Catalog) -> None:
    problems = []
    bottoms = catalog.bottom_groups()
    for group in catalog.fakir_groups():
        grain = catalog.group_entry(group).grain_diameter_mm
        match = [b for b in bottoms if _same_grain(catalog.group_entry(b).grain_diameter_mm, grain)]
        if not match:
            entry = catalog.group_entry(group)
            problems.append(
                Problem(
                    str(entry.folder / METADATA_FILE),
                    f"fakir plane with grain_diameter_mm={grain} has no reference: no dataset "
                    f"without nails has that grain size (theta2 and lambda are taken from it)",
                    "add a dataset of the same grains on the plane without nails, or exclude "
                    "this one",
                )
            )
            continue
        catalog.reference[group] = match[0]
    if problems:
        raise InputError(problems, title="missing bottom reference")
