"""The rules of the domain, each written once: equal grain sizes, planes, fit groups, references.

A *dataset* is one folder of raw logs: one grain size poured on one plane. Datasets of the same
grain size and plane form a *fit group* (one dataset, or several pooled ones). Every group on a
fakir plane is referred to the group of the same grain size on the plane without nails, its
*bottom reference*: the fakir fit holds theta2 and lambda at that group's values. The catalog
resolves every reference once; later stages carry it forward as the ``reference_dataset`` and
``is_fakir`` columns and join on them instead of matching grain sizes again.

Pure: no file I/O, and no numpy or pandas, because the workflow builds its job graph from this
at parse time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError, Problem
from .words import plural

# Two grain diameters are the same grain size when they differ by less than this, relatively.
GRAIN_RTOL = 1e-6
# Nail diameters and spacings are compared as written, to this many decimals of a millimetre.
LENGTH_DECIMALS = 9

METADATA_FILE = "dataset.yaml"
EVENTS_FILE = "avalanches.csv"
# A dataset given as traces instead of an event table: runs.csv and one trace per run.
RUNS_FILE = "runs.csv"
TRACES_DIR = "traces"
SOURCE_EVENTS, SOURCE_TRACES = "events", "traces"
LATTICES = ("square", "triangular")
# The two stability curves: where a layer starts flowing, and the thickness left when it stops.
CURVES = ("start", "stop")


# Decimals of a millimetre a grain size keeps as a key of a join or a set (tables round-trip it
# to 10 significant digits; 1e-6 mm is far below any sieve's resolution).
GRAIN_KEY_DECIMALS = 6


def grain_key(grain_diameter_mm):
    """The grain size as a key for joins and sets: rounded to 1e-6 mm (a pandas Series too)."""
    if hasattr(grain_diameter_mm, "round"):
        return grain_diameter_mm.astype(float).round(GRAIN_KEY_DECIMALS)
    return round(float(grain_diameter_mm), GRAIN_KEY_DECIMALS)


# The words a yes/no cell may hold (any case), beside booleans and the integers 1 and 0.
YES_WORDS = ("true", "yes", "1", "pass", "ok")
NO_WORDS = ("false", "no", "0", "fail")


def parse_flag(value, missing=None):
    """A yes/no table cell as a bool: booleans, 1/0 and the words of YES_WORDS and NO_WORDS
    (any case); ``missing`` for an empty cell (None, NaN, NA, blank text) or one that is
    neither.  The one reader of every flag column (identified, crossover, pass, ...)."""
    if isinstance(value, bool):
        return value
    if value is None:
        return missing
    if isinstance(value, float) and value in (0.0, 1.0):
        return value == 1.0  # a 1/0 column with blanks reads as floats
    # numpy's booleans and integers print as the words; NaN, pandas' NA and blanks as none
    text = str(value).strip().lower()
    if text in YES_WORDS:
        return True
    if text in NO_WORDS:
        return False
    return missing


def same_grain(a: float, b: float) -> bool:
    """True when two grain diameters (mm) denote the same grain size."""
    a, b = float(a), float(b)
    return abs(a - b) <= GRAIN_RTOL * max(abs(a), abs(b))


def _length_or_none(value) -> float | None:
    """A length in mm, or None for "no nails" (None, NaN or an empty table cell)."""
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def is_fakir_spacing(nail_spacing_mm) -> bool:
    """True for a plane with nails: a finite nail spacing (None, NaN or empty mean no nails)."""
    return _length_or_none(nail_spacing_mm) is not None


def is_fakir(metadata: Mapping) -> bool:
    """True when a dataset's metadata (or a table row) describes a plane with nails: a row's
    ``is_fakir`` column where it has one (the catalog's word, carried forward by the tables),
    else its nail spacing."""
    flag = parse_flag(metadata.get("is_fakir"))
    return flag if flag is not None else is_fakir_spacing(metadata.get("nail_spacing_mm"))


def fakir_rows(table) -> list[bool]:
    """``is_fakir`` of every row of a table (a DataFrame), in order."""
    return [is_fakir(row) for row in table.to_dict("records")]


def bottom_rows(table):
    """The rows of a table (a DataFrame) on planes without nails, all its columns kept (an
    empty table too: a boolean list would select columns instead)."""
    return table.iloc[[i for i, fakir in enumerate(fakir_rows(table)) if not fakir]]


def obstacles_per_mm2(spacing_mm: float, lattice: str = "square") -> float:
    """Obstacles per unit area for nearest-neighbour spacing Delta (mm^-2)."""
    if lattice == "square":
        return 1.0 / spacing_mm**2
    if lattice == "triangular":
        return 2.0 / (math.sqrt(3.0) * spacing_mm**2)
    raise ValueError(f"unknown lattice {lattice!r}; expected one of {', '.join(LATTICES)}")


def forest_abscissa(
    nail_diameter_mm, nail_spacing_mm, grain_diameter_mm, lattice: str = "square"
) -> float:
    """x = D d_g n, the abscissa of the collapse (Fig. 6): D d_g / Delta^2 on a square lattice.

    0 on a plane without nails.
    """
    spacing = _length_or_none(nail_spacing_mm)
    if spacing is None:
        return 0.0
    diameter, grain = float(nail_diameter_mm), float(grain_diameter_mm)
    if lattice == "square":
        return diameter * grain / spacing**2
    return diameter * grain * obstacles_per_mm2(spacing, lattice)


# The key of the plane without nails: an infinite spacing, so that it sorts before every fakir
# plane (largest spacing first) and is labelled Delta = infinity, as in the paper.
NO_NAILS_KEY = (0.0, math.inf)


@dataclass(frozen=True)
class Plane:
    """The plane a layer rests on: no nails, or nails of diameter D at a lattice spacing Delta."""

    nail_diameter_mm: float | None = None
    nail_spacing_mm: float | None = None

    @classmethod
    def of(cls, metadata: Mapping) -> Plane:
        spacing = _length_or_none(metadata.get("nail_spacing_mm"))
        if spacing is None:
            return cls()
        return cls(float(metadata["nail_diameter_mm"]), spacing)

    @property
    def is_fakir(self) -> bool:
        return self.nail_spacing_mm is not None

    @property
    def key(self) -> tuple:
        """Equal for the same plane: NO_NAILS_KEY or the rounded (diameter, spacing)."""
        if not self.is_fakir:
            return NO_NAILS_KEY
        return (
            round(self.nail_diameter_mm, LENGTH_DECIMALS),
            round(self.nail_spacing_mm, LENGTH_DECIMALS),
        )

    def describe(self) -> str:
        if not self.is_fakir:
            return "no nails"
        return f"D={self.nail_diameter_mm:g} mm, spacing={self.nail_spacing_mm:g} mm"


@dataclass(frozen=True)
class Entry:
    """One dataset of the catalog: its id (the folder name), folder and validated metadata."""

    id: str
    folder: Path
    metadata: dict
    # How its events are given: SOURCE_EVENTS (avalanches.csv) or SOURCE_TRACES (runs.csv and
    # traces/, from which the workflow detects them).
    source: str = SOURCE_EVENTS

    @property
    def from_traces(self) -> bool:
        return self.source == SOURCE_TRACES

    def raw_files(self) -> list[Path]:
        """The raw files of the dataset, in a stable order: what its results depend on."""
        if not self.from_traces:
            return [self.folder / METADATA_FILE, self.folder / EVENTS_FILE]
        traces = sorted((self.folder / TRACES_DIR).glob("run_*.csv"))
        return [self.folder / METADATA_FILE, self.folder / RUNS_FILE, *traces]

    @property
    def grain_diameter_mm(self) -> float:
        return float(self.metadata["grain_diameter_mm"])

    @property
    def plane(self) -> Plane:
        return Plane.of(self.metadata)

    @property
    def is_fakir(self) -> bool:
        return self.plane.is_fakir


@dataclass
class Catalog:
    """The datasets, grouped into fit groups, each fakir group linked to its bottom reference."""

    entries: dict[str, Entry]
    groups: dict[str, list[str]] = field(default_factory=dict)
    reference: dict[str, str] = field(default_factory=dict)  # fakir group -> bottom group
    # One grain size: its bottom group first, then its fakir groups (fitted in one job).
    series: dict[str, list[str]] = field(default_factory=dict)

    def group_entry(self, group: str) -> Entry:
        return self.entries[self.groups[group][0]]

    def is_fakir_group(self, group: str) -> bool:
        return self.group_entry(group).is_fakir

    def bottom_groups(self) -> list[str]:
        return [g for g in self.groups if not self.is_fakir_group(g)]

    def fakir_groups(self) -> list[str]:
        return [g for g in self.groups if self.is_fakir_group(g)]

    def groups_with_grain(self, grain_diameter_mm: float) -> list[str]:
        return [
            g
            for g in self.groups
            if same_grain(self.group_entry(g).grain_diameter_mm, grain_diameter_mm)
        ]

    def group_of(self, dataset_id: str) -> str:
        for group, members in self.groups.items():
            if dataset_id in members:
                return group
        raise KeyError(dataset_id)

    def series_of(self, group: str) -> str:
        for series, groups in self.series.items():
            if group in groups:
                return series
        raise KeyError(group)

    def series_by_grain(self) -> list[str]:
        """The series in the order of their grain sizes (their ids sort as text: dg10 < dg2)."""
        return sorted(
            self.series, key=lambda s: self.group_entry(self.series[s][0]).grain_diameter_mm
        )

    def series_datasets(self, series: str) -> list[str]:
        """Every dataset of a series, group by group."""
        return [d for g in self.series[series] for d in self.groups[g]]

    def series_groups(self, series: str) -> dict[str, dict]:
        """The fit groups of one series, bottom first: {group: {"datasets": [ids],
        "reference": its bottom group, or None}} (what a series job fits)."""
        return {
            group: {"datasets": list(self.groups[group]), "reference": self.reference.get(group)}
            for group in self.series[series]
        }

    def group_metadata(self, group: str) -> dict[str, dict]:
        """{dataset id: metadata} of one group's datasets."""
        return {d: self.entries[d].metadata for d in self.groups[group]}


def catalog_of(datasets: Iterable, pool_duplicates: bool = False) -> Catalog:
    """The catalog of datasets in memory (objects with ``id``, ``folder`` and ``metadata``, as
    the loader and the bench make them): their groups, series and bottom references."""
    return build_catalog((Entry(d.id, d.folder, d.metadata) for d in datasets), pool_duplicates)


def group_id(dataset_ids: Iterable[str]) -> str:
    """The id of a fit group: its dataset ids, sorted, joined by '+'."""
    return "+".join(sorted(dataset_ids))


def series_id(grain_diameter_mm: float) -> str:
    """The id of a grain size's series, e.g. dg0.75 (enough digits to tell grain sizes apart)."""
    return f"dg{float(grain_diameter_mm):.9g}"


def build_catalog(entries: Iterable[Entry], pool_duplicates: bool = False) -> Catalog:
    """Group the datasets and link every fakir group to its bottom reference.

    Raises one InputError naming every dataset id used twice, every unpooled pair of datasets
    with the same grain size and plane, and every fakir plane without a bottom reference.
    """
    by_id: dict[str, Entry] = {}
    problems: list[Problem] = []
    for entry in entries:
        if entry.id in by_id:
            problems.append(
                Problem(
                    str(entry.folder),
                    f"dataset id '{entry.id}' is also used by {by_id[entry.id].folder}",
                    "give each dataset folder a unique name",
                )
            )
        else:
            by_id[entry.id] = entry
    if problems:
        raise InputError(problems, title="duplicate datasets")
    catalog = Catalog(dict(sorted(by_id.items())))
    _group(catalog, pool_duplicates)
    _link_references(catalog)
    for bottom in catalog.bottom_groups():
        fakirs = sorted(g for g, ref in catalog.reference.items() if ref == bottom)
        catalog.series[series_id(catalog.group_entry(bottom).grain_diameter_mm)] = [bottom, *fakirs]
    catalog.series = dict(sorted(catalog.series.items()))
    return catalog


def _group(catalog: Catalog, pool_duplicates: bool) -> None:
    by_key: dict[tuple, list[str]] = {}
    for entry in catalog.entries.values():
        key = next(
            (
                k
                for k in by_key
                if k[1] == entry.plane.key and same_grain(k[0], entry.grain_diameter_mm)
            ),
            (entry.grain_diameter_mm, entry.plane.key),
        )
        by_key.setdefault(key, []).append(entry.id)
    problems = []
    for (grain, _), ids in by_key.items():
        ids = sorted(ids)
        if len(ids) > 1 and not pool_duplicates:
            plane = catalog.entries[ids[0]].plane.describe()
            problems.append(
                Problem(
                    ", ".join(str(catalog.entries[i].folder / METADATA_FILE) for i in ids),
                    f"{len(ids)} datasets share grain_diameter_mm={grain} and plane ({plane})",
                    "set 'pool_duplicates: true' in config to fit them together, or exclude all "
                    "but one with 'exclude'",
                )
            )
        catalog.groups[group_id(ids)] = ids
    if problems:
        raise InputError(problems, title="duplicate datasets")
    catalog.groups = dict(sorted(catalog.groups.items()))


def _link_references(catalog: Catalog) -> None:
    problems = []
    bottoms = catalog.bottom_groups()
    for group in catalog.fakir_groups():
        entry = catalog.group_entry(group)
        grain = entry.grain_diameter_mm
        match = [b for b in bottoms if same_grain(catalog.group_entry(b).grain_diameter_mm, grain)]
        if not match:
            have = sorted({catalog.group_entry(b).grain_diameter_mm for b in bottoms})
            problems.append(
                Problem(
                    str(entry.folder / METADATA_FILE),
                    f"fakir plane with grain_diameter_mm={grain} has no reference: no dataset "
                    f"without nails has that grain size (theta2 and lambda are taken from it); "
                    f"grain sizes without nails: {', '.join(f'{g:g}' for g in have) or 'none'}",
                    "add a dataset of the same grains on the plane without nails, or exclude "
                    "this one",
                )
            )
            continue
        catalog.reference[group] = match[0]
    if problems:
        raise InputError(problems, title="missing bottom reference")


# Physical plausibility of a dataset, checked before any fit (io.plausibility applies them).
# The layer poured at the start of a run, h/d_g: thinner than half a grain it covers no plane and
# no avalanche can sweep it, thicker than 100 grains it is no thin layer on a rough incline (the
# paper pours h/d_g <~ 20). A value outside is almost always a unit slip (g/kg, mm/cm/m).
POUR_H_OVER_D_RANGE = (0.5, 100.0)
# Where a unit slip's correction should land a pour to count as the likely cause: the middle
# of the range, where real pours lie (the bundled logs pour 4-20 grains).
POUR_H_OVER_D_TYPICAL = (2.0, 50.0)
# A plane shorter or narrower than this (mm) is a length written in metres.
PLANE_MIN_MM = 10.0
# A plane must hold many grains along each side for a layer to form on it.
PLANE_MIN_GRAINS = 20


# The paper's design (Benito et al. 2012, the bundled logs'): its grain sizes, each on the plane
# without nails and on two fakir planes of D = 2 mm nails at 10 sqrt(2) and 5 sqrt(2) mm.
PAPER_GRAINS_MM = (0.13, 0.2, 0.33, 0.5, 0.75, 1.0, 1.2)
PAPER_FAKIR_PLANES_MM = ((2.0, 10 * math.sqrt(2)), (2.0, 5 * math.sqrt(2)))
# Nail sizes match the paper's to this many mm (the logs write 14.1421 for 10 sqrt(2)).
PAPER_LENGTH_TOLERANCE_MM = 0.01
# The grain sizes the paper's figures show: Fig. 2 three without nails, Fig. 4 one on every
# plane (also the forest's material).
PAPER_SHOWN_GRAINS_MM = (0.33, 0.75, 1.2)
PAPER_SHOWN_GRAIN_MM = 0.75
# At most this many grain sizes side by side (Fig. 2) when the data choose them.
SHOWN_GRAINS_MAX = 3


def shows_papers_grains(grains_mm: Iterable[float]) -> bool:
    """Whether a figure's grain sizes are the paper's three of Fig. 2 (then the text may say
    "as in fig. 2 of the original")."""
    grains = sorted(float(g) for g in grains_mm)
    return len(grains) == len(PAPER_SHOWN_GRAINS_MM) and all(
        same_grain(a, b) for a, b in zip(grains, PAPER_SHOWN_GRAINS_MM, strict=True)
    )


def is_paper_design(entry: Entry) -> bool:
    """Whether a dataset is one of the paper's: one of its grain sizes on one of its planes."""
    if not any(same_grain(entry.grain_diameter_mm, g) for g in PAPER_GRAINS_MM):
        return False
    plane = entry.plane
    if not plane.is_fakir:
        return True
    return any(
        abs(plane.nail_diameter_mm - d) <= PAPER_LENGTH_TOLERANCE_MM
        and abs(plane.nail_spacing_mm - s) <= PAPER_LENGTH_TOLERANCE_MM
        for d, s in PAPER_FAKIR_PLANES_MM
    )


def datasets_are_the_papers(catalog: Catalog) -> bool:
    """The one rule of what is compared with the paper's numbers by default: the datasets are
    the paper's when every one of them is of the paper's design (its grain sizes and planes).
    Logs of another design are compared only with a validation file of one's own."""
    return all(is_paper_design(entry) for entry in catalog.entries.values())


def compares_with_paper(validate: bool, own_validation_file: bool, catalog: Catalog) -> bool:
    """Whether a run compares its numbers with a validation file (results/validation.csv): when
    the config asks (``validate``), when it names a validation file of its own, or when the
    datasets are the paper's (then the paper's numbers are compared, and enforced only with
    ``validate``). Logs of another design are never held against the paper's numbers unasked."""
    return bool(validate or own_validation_file or datasets_are_the_papers(catalog))


def bottom_grains_mm(catalog: Catalog) -> list[float]:
    """The grain sizes on the plane without nails, ascending."""
    return sorted({catalog.group_entry(g).grain_diameter_mm for g in catalog.bottom_groups()})


def _has_grain(grains: list[float], grain: float) -> bool:
    return any(same_grain(grain, g) for g in grains)


def shown_grain_mm(catalog: Catalog) -> float:
    """The grain size shown alone (Fig. 4, the forest's material) when the config names none:
    the paper's (0.75 mm) where the data have it without nails; else, among the grain sizes
    without nails, the one with the most fakir planes, and among as many the middle one (the
    smaller of two middle ones)."""
    grains = bottom_grains_mm(catalog)
    if _has_grain(grains, PAPER_SHOWN_GRAIN_MM):
        return PAPER_SHOWN_GRAIN_MM
    planes = {g: 0 for g in grains}
    for group in catalog.fakir_groups():
        planes[catalog.group_entry(catalog.reference[group]).grain_diameter_mm] += 1
    most = max(planes.values())
    tied = [g for g, n in planes.items() if n == most]
    return tied[(len(tied) - 1) // 2]


def shown_grains_mm(catalog: Catalog) -> list[float]:
    """The grain sizes shown side by side (Fig. 2) when the config names none: the paper's three
    where the data have them all without nails; else every grain size without nails when there
    are at most SHOWN_GRAINS_MAX, or the smallest, the middle one and the largest."""
    grains = bottom_grains_mm(catalog)
    if all(_has_grain(grains, g) for g in PAPER_SHOWN_GRAINS_MM):
        return list(PAPER_SHOWN_GRAINS_MM)
    if len(grains) <= SHOWN_GRAINS_MAX:
        return grains
    return [grains[0], grains[(len(grains) - 1) // 2], grains[-1]]


# Below this many fakir planes their scatter about the collapse line (tau) cannot be estimated:
# the collapse takes tau = 0, and every output that quotes its slope says so (scatter_caveat).
MIN_PLANES_FOR_SCATTER = 3


def scatter_caveat(collapse: Mapping) -> str | None:
    """What an output quoting the collapse slope adds when the planes could not tell their
    scatter about the line (a collapse summary with ``scatter_estimated`` false); None when the
    scatter was estimated or the summary does not say (a slope given by hand)."""
    if collapse.get("scatter_estimated") is not False:
        return None
    n = collapse.get("n_planes")
    planes = "" if n is None else f"{plural(int(n), 'plane', in_words=False)}, "
    return (
        f"the scatter of the planes about the collapse line is unknown ({planes}fewer than "
        f"{MIN_PLANES_FOR_SCATTER}): the slope's interval assumes tau = 0, that the planes lie "
        "on the line"
    )


# The conversion of a weighing into a layer thickness (science.thickness.weighings,
# science.likelihood.censoring, io.plausibility).
def mm_per_g(metadata: dict) -> float:
    """Thickness of 1 g of grains spread over the plane at the nominal packing, in mm."""
    area_m2 = metadata["plane_length_mm"] * metadata["plane_width_mm"] * 1e-6
    # g -> kg (1e-3) and m -> mm (1e3) cancel: h_mm = M_g / (rho phi S_m2)
    return 1.0 / (metadata["grain_density_kg_m3"] * metadata["packing_fraction"] * area_m2)
