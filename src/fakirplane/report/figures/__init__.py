"""The figures the pipeline draws: one module each, registered here by name.

A figure module (``fakirplane.report.figures.<name>``) declares ``FIGURE = Figure(...)``:

- ``caption``, the text of the report and of the rule's documentation;
- ``inputs(context)``, the result files it plots, by role (the rule's inputs; a figure asks only
  for what it draws, so that ``snakemake results/figures/fig4.pdf`` runs only that figure's
  series);
- ``settings(context)``, the configuration values it uses (the rule's params: changing one
  redraws only the figures that use it);
- ``draw(files, settings)``, the figure and its plotted numbers, from the files by role;
- ``data``, the contract of the CSV of plotted numbers (``contracts``), and ``paper``, whether
  it is one of the paper's numbered figures (the manuscript includes those).

Light on purpose: the workflow reads every declaration while it builds its job graph, so a
figure module imports its drawing code (matplotlib) inside ``draw``.  Which raw files each
figure is computed from (the provenance) is derived from its inputs (``raw_inputs``).  Adding a
figure is one new module and one line in ``MODULES``.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ...domain import EVENTS_FILE, METADATA_FILE, Catalog

Files = Mapping[str, "str | list[str]"]

# The registry: every figure by name, and the module that declares it.
MODULES = {
    "fig1": "fakirplane.report.figures.fig1",
    "fig2": "fakirplane.report.figures.fig2",
    "fig3": "fakirplane.report.figures.fig3",
    "fig4": "fakirplane.report.figures.fig4",
    "fig5": "fakirplane.report.figures.fig5",
    "fig6": "fakirplane.report.figures.fig6",
    "fig7": "fakirplane.report.figures.fig7",
    "fig8": "fakirplane.report.figures.fig8",
    "model_residuals": "fakirplane.report.figures.model_residuals",
}


@dataclass(frozen=True)
class Context:
    """What a figure's inputs and settings depend on: the configuration and the datasets the
    workflow found."""

    config: Mapping
    catalog: Catalog

    def series(self) -> list[str]:
        return sorted(self.catalog.series)

    def series_with_grains(self, grains_mm: Iterable[float]) -> list[str]:
        """The series of these grain sizes (each a grain size of the data)."""
        return sorted(
            {
                self.catalog.series_of(group)
                for grain in grains_mm
                for group in self.catalog.groups_with_grain(float(grain))
            }
        )

    def forest_reference_series(self) -> list[str]:
        """The series whose bottom fits describe the forest scenarios' material (Fig. 8 and
        the forest stage)."""
        return self.series_with_grains([self.config["forest"]["reference_grain_diameter_mm"]])

    def raw_files(self, datasets: Iterable[str]) -> list[str]:
        raw = Path(self.config["raw_data"])
        return [str(raw / d / name) for d in datasets for name in (METADATA_FILE, EVENTS_FILE)]


def series_files(series: Iterable[str], name: str) -> list[str]:
    """results/series/<series>/<name> of each series."""
    return [f"results/series/{s}/{name}" for s in series]


def fits_and_points(series: Iterable[str]) -> dict[str, list[str]]:
    series = list(series)
    return {"points": series_files(series, "points.csv"), "fits": series_files(series, "fits.json")}


def _nothing(context: Context) -> dict:
    return {}


@dataclass(frozen=True)
class Figure:
    """One figure's declaration (the module docstring says what each field is)."""

    caption: str
    draw: Callable[[Files, Mapping], tuple]
    inputs: Callable[[Context], Files] = field(default=_nothing)
    settings: Callable[[Context], Mapping] = field(default=_nothing)
    data: str = "FIGURE_DATA"
    paper: bool = False


@functools.cache
def figure(name: str) -> Figure:
    """The declaration of figure ``name``."""
    if name not in MODULES:
        raise KeyError(f"no figure named {name!r}; the figures are {', '.join(MODULES)}")
    return importlib.import_module(MODULES[name]).FIGURE


def paper_figures() -> list[str]:
    """The paper's numbered figures, in the registry's order (the manuscript's)."""
    return [name for name in MODULES if figure(name).paper]


def _paths(files: Files) -> list[str]:
    out = []
    for value in files.values():
        out += [value] if isinstance(value, str) else list(value)
    return out


def raw_inputs(name: str, context: Context) -> list[str]:
    """The raw files figure ``name`` is computed from, derived from its inputs: a series'
    files come from the datasets of that series, anything gathered over the series (the
    collapse and its tables) from every dataset."""
    datasets: set[str] = set()
    for path in _paths(figure(name).inputs(context)):
        parts = Path(path).parts
        if parts[:2] == ("results", "series") and len(parts) > 2:
            datasets.update(context.catalog.series_datasets(parts[2]))
        elif parts[:1] == ("results",):
            datasets.update(context.catalog.entries)
    return context.raw_files(sorted(datasets))
