"""The figures the pipeline draws: one module each, registered here by name.

A figure module (``fakirplane.report.figures.<name>``) declares ``FIGURE = Figure(...)``:

- ``caption``, the text of the report and of the rule's documentation.  A figure the manuscript
  shows gives its words once (a ``report.captions.Caption``): as a sequence of parts where the
  caption says the same whatever the data (Figs. 1, 3, 7), or as a function of the facts of the
  data (``Context.caption_facts``) where it states what the figure draws of them (its grain
  sizes, planes, the few-plane caveat).  ``caption_of`` renders the words for the report,
  ``caption_tex`` for the manuscript (whose ``\\FigOneCaption`` and so on are written from them
  and from the same facts).  A figure only the report shows may give a plain string;
- ``inputs(context)``, the result files it plots, by role (the rule's inputs; a figure asks only
  for what it draws, so that ``snakemake results/figures/fig4.pdf`` runs only that figure's
  series);
- ``options``, the settings a user may give it under ``figures.<name>`` in the config, as
  JSON-schema properties with their defaults (``Context.options`` validates the config against
  them: the workflow's own schema knows no figure);
- ``settings(context)``, the values it uses (the rule's params: changing one redraws only the
  figures that use it), from its options and the rest of the config;
- ``draw(files, settings)``, the figure and its plotted numbers, from the files by role;
- ``data``, the contract of the CSV of plotted numbers (``contracts``), and ``paper``, whether
  it is one of the paper's numbered figures (the manuscript includes those).

Light on purpose: the workflow reads every declaration while it builds its job graph, so a
figure module imports its drawing code (matplotlib) inside ``draw``.  Which raw files each
figure is computed from (the provenance) is derived from its inputs (``raw_inputs``).  Adding a
figure is one new module and one line in ``MODULES``.
"""

from __future__ import annotations

import copy
import functools
import importlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ...domain import (
    Catalog,
    Plane,
    bottom_grains_mm,
    same_grain,
    shown_grain_mm,
    shown_grains_mm,
)
from ...errors import InputError, Problem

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

    @functools.cached_property
    def _options(self) -> dict[str, dict]:
        return figure_options(self.config.get("figures") or {})

    def options(self, name: str) -> dict:
        """Figure ``name``'s options: the config's ``figures.<name>`` with the declared
        defaults filled in (InputError naming every bad key)."""
        return self._options[name]

    def all_options(self) -> dict[str, dict]:
        """Every figure's options (a copy), by figure name, the grain sizes derived from the
        datasets where the config leaves them out (as the figures use them)."""
        options = copy.deepcopy(self._options)
        options["fig2"]["grain_diameters_mm"] = self.fig2_grains_mm()
        options["fig4"]["grain_diameter_mm"] = self.fig4_grain_mm()
        return options

    def check_options(self) -> None:
        """Raise InputError now if any figure's options are bad, or a grain size the config
        names is none of the data's (the workflow calls it while it builds its graph, so that a
        typo stops the run before any job)."""
        self._options  # noqa: B018 - computing it is the check
        have = bottom_grains_mm(self.catalog)
        named = {
            "figures.fig2.grain_diameters_mm": self.options("fig2")["grain_diameters_mm"] or [],
            "figures.fig4.grain_diameter_mm": [self.options("fig4")["grain_diameter_mm"]],
            "forest.reference_grain_diameter_mm": [
                self.config["forest"].get("reference_grain_diameter_mm")
            ],
        }
        problems = [
            Problem(
                "the config",
                f"{key} = {grain:g}: no dataset on the plane without nails has this grain size",
                f"name one of {', '.join(f'{g:g}' for g in have)} (mm), or leave the key out "
                "to have it derived from the datasets",
            )
            for key, grains in named.items()
            for grain in grains
            if grain is not None and not any(same_grain(grain, g) for g in have)
        ]
        if problems:
            raise InputError(problems, title="grain sizes named in the config")

    def fig2_grains_mm(self) -> list[float]:
        """Fig. 2's grain sizes: figures.fig2.grain_diameters_mm, else derived from the data."""
        return self.options("fig2")["grain_diameters_mm"] or shown_grains_mm(self.catalog)

    def fig4_grain_mm(self) -> float:
        """Fig. 4's grain size: figures.fig4.grain_diameter_mm, else derived from the data."""
        given = self.options("fig4")["grain_diameter_mm"]
        return shown_grain_mm(self.catalog) if given is None else given

    def forest_reference_grain_mm(self) -> float:
        """The forest's material (its bottom fits): forest.reference_grain_diameter_mm, else
        the grain size Fig. 4 would show when the config names none."""
        given = self.config["forest"].get("reference_grain_diameter_mm")
        return shown_grain_mm(self.catalog) if given is None else given

    def series(self) -> list[str]:
        return sorted(self.catalog.series)

    def fakir_planes(self, grain_mm: float | None = None) -> list[Plane]:
        """The fakir planes of the data (of one grain size), once each, the widest first."""
        groups = [
            self.catalog.group_entry(g)
            for g in self.catalog.fakir_groups()
            if grain_mm is None
            or same_grain(self.catalog.group_entry(g).grain_diameter_mm, grain_mm)
        ]
        planes = {e.plane.key: e.plane for e in groups}
        return [planes[k] for k in sorted(planes, key=lambda k: (-k[1], k[0]))]

    def caption_facts(self) -> dict:
        """What the data-driven captions state of the data, as plain values (the workflow hands
        them to the manuscript's macros too, so that both captions say the same): the grain
        sizes of Figs. 2 and 4, the spacings of Fig. 4's fakir planes and of all (widest
        first), the planes of the collapse (one per fakir group) and Fig. 8's scenario."""
        scenarios = sorted(self.config["forest"].get("scenarios") or {})
        return {
            "fig2_grains_mm": [float(g) for g in self.fig2_grains_mm()],
            "fig4_grain_mm": float(self.fig4_grain_mm()),
            "fig4_spacings_mm": [
                float(p.nail_spacing_mm) for p in self.fakir_planes(self.fig4_grain_mm())
            ],
            "spacings_mm": sorted({float(p.nail_spacing_mm) for p in self.fakir_planes()})[::-1],
            "n_collapse_planes": len(self.catalog.fakir_groups()),
            "forest_scenario": scenarios[0] if scenarios else None,
        }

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
        return self.series_with_grains([self.forest_reference_grain_mm()])

    def raw_files(self, datasets: Iterable[str]) -> list[str]:
        """The raw files of these datasets (an event table's two, a traces dataset's all)."""
        return [str(p) for d in datasets for p in self.catalog.entries[d].raw_files()]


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

    caption: str | Sequence | Callable[[Mapping], Sequence]
    draw: Callable[[Files, Mapping], tuple]
    inputs: Callable[[Context], Files] = field(default=_nothing)
    settings: Callable[[Context], Mapping] = field(default=_nothing)
    options: Mapping[str, Mapping] = field(default_factory=dict)
    data: str = "FIGURE_DATA"
    paper: bool = False


@functools.cache
def figure(name: str) -> Figure:
    """The declaration of figure ``name``."""
    if name not in MODULES:
        raise KeyError(f"no figure named {name!r}; the figures are {', '.join(MODULES)}")
    return importlib.import_module(MODULES[name]).FIGURE


def _fill_defaults(validator_class):
    """A validator that also writes each property's default where the value leaves it out (as
    Snakemake's own validation does for the workflow's schema)."""
    from jsonschema import validators

    check_properties = validator_class.VALIDATORS["properties"]

    def properties(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for key, sub in properties.items():
                if "default" in sub:
                    instance.setdefault(key, copy.deepcopy(sub["default"]))
        yield from check_properties(validator, properties, instance, schema)

    return validators.extend(validator_class, {"properties": properties})


CONFIG_FILE = "the config (figures)"


def figure_options(given: Mapping) -> dict[str, dict]:
    """Every figure's options from the config's ``figures`` mapping (a copy: the config is left
    as given), defaults filled in; every unknown figure, unknown key and bad value at once."""
    from jsonschema import Draft202012Validator

    problems = []
    if not isinstance(given, Mapping):
        raise InputError(
            [
                Problem(
                    CONFIG_FILE, f"figures must be a mapping, got {given!r}", "see config/README.md"
                )
            ],
            title="invalid figure settings",
        )
    for name in sorted(set(given) - set(MODULES)):
        problems.append(
            Problem(
                CONFIG_FILE,
                f"figures.{name}: no figure of that name",
                f"the figures are {', '.join(MODULES)}",
            )
        )
    validator_class = _fill_defaults(Draft202012Validator)
    resolved = {}
    for name in MODULES:
        declared = figure(name).options
        value = copy.deepcopy(dict(given.get(name) or {}))
        schema = {"type": "object", "additionalProperties": False, "properties": dict(declared)}
        for error in sorted(validator_class(schema).iter_errors(value), key=str):
            key = ".".join(["figures", name, *map(str, error.absolute_path)])
            if error.validator == "additionalProperties":
                fix = f"the options of {name} are {', '.join(declared) or 'none'}"
            else:
                fix = declared.get(str(next(iter(error.absolute_path), "")), {}).get(
                    "description", "see config/README.md"
                )
            problems.append(Problem(CONFIG_FILE, f"{key}: {error.message}", fix))
        resolved[name] = value
    if problems:
        raise InputError(problems, title="invalid figure settings")
    return resolved


def _words(name: str, facts: Mapping) -> Sequence:
    """Figure ``name``'s caption as its parts (``report.captions.Caption``) for these facts."""
    caption = figure(name).caption
    return caption(facts) if callable(caption) else caption


def caption_of(name: str, context: Context) -> str:
    """Figure ``name``'s caption in the report for these data (a plain string as declared, or
    its words in plain text after 'Fig. N: ')."""
    from ..captions import plain_text

    if isinstance(figure(name).caption, str):
        return figure(name).caption
    words = _words(name, context.caption_facts())
    return f"Fig. {name.removeprefix('fig')}: {plain_text(words)}"


def caption_tex(name: str, facts: Mapping):
    """Figure ``name``'s caption in the manuscript, from the facts of ``Context.caption_facts``
    (the same words as ``caption_of``; LaTeX numbers the figure)."""
    from ..captions import latex

    return latex(_words(name, facts))


def shared_captions() -> list[str]:
    """The figures whose caption the report and the manuscript share: words of
    ``report.captions`` (parts, or a function of the data's facts), not a plain string."""
    return [name for name in MODULES if not isinstance(figure(name).caption, str)]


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
