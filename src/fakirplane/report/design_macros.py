"""The manuscript's words for the design the data have: which sentences apply, and the grain
sizes, planes and spacings they name.

The text (manuscript/manuscript.tex) says "as in fig. 2 of the original", compares with the
published values or names "the two fakir planes" only where the data and the config support it:
each such sentence is conditional on a flag (``\\ifnum\\ComparesWithPaper=1``) or built from the
data (``\\SpacingsMm``).  The rules behind the flags are the domain's
(``domain.compares_with_paper``, ``domain.datasets_are_the_papers``,
``domain.shows_papers_grains``, ``domain.scatter_caveat``); the workflow evaluates the ones that
need the catalog while it builds its graph and hands them to the tables job as the settings'
``design``: ``validation_table`` (a comparison is made: the first rule), ``compares_with_paper``
(of the paper's numbers, not a validation file of the project's own, ``validation_file``),
``paper_design`` (the second rule) and ``caption_facts``
(what the figures draw of the data, ``figures.Context.caption_facts``: the captions of the
manuscript are written from them by the same functions as the report's).  Each function here
takes the macros' ``Results``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from ..domain import (
    fakir_rows,
    grain_key,
    parse_flag,
    scatter_caveat,
    shows_papers_grains,
)
from ..words import listing, number_word, plural
from .figures import caption_tex
from .latex import TexSafe


def _design(r: Any) -> Mapping:
    return r.settings["design"]


def compares_with_paper(r: Any) -> int:
    """1 when the numbers compared (results/validation.csv) are the paper's published ones."""
    return int(bool(_design(r)["compares_with_paper"]))


def has_validation_table(r: Any) -> int:
    """1 when the run compares its numbers with a validation file: the paper's, or the
    project's own (``validation_file``)."""
    return int(bool(_design(r)["validation_table"]))


def validation_file(r: Any) -> str:
    """The project's own validation file as the config names it ('' for the paper's numbers)."""
    return _design(r)["validation_file"] or ""


def paper_design(r: Any) -> int:
    return int(bool(_design(r)["paper_design"]))


def synthetic_logs(r: Any) -> int:
    """1 when every dataset says it was written by a simulator (datasets.csv, synthetic)."""
    flags = [parse_flag(v, False) for v in r.datasets.get("synthetic", [])]
    return int(bool(flags) and all(flags))


def bundled_logs(r: Any) -> int:
    """1 for the bundled logs: simulated, every one of the paper's design (what the text says
    of the virtual bench that wrote them holds only for them)."""
    return int(paper_design(r) and synthetic_logs(r))


def scatter_estimated(r: Any) -> int:
    """0 where the collapse could not estimate the planes' scatter (too few planes)."""
    return int(scatter_caveat(r.collapse) is None)


def _fig2_grains_mm(r: Any) -> list[float]:
    return _design(r)["caption_facts"]["fig2_grains_mm"]


def fig2_as_paper(r: Any) -> int:
    """1 when Fig. 2 draws the paper's three grain sizes (its equivalence claim holds)."""
    return int(shows_papers_grains(_fig2_grains_mm(r)))


def fig2_shows(r: Any) -> str:
    """What Fig. 2 shows: 'three grain sizes', 'one grain size'."""
    return plural(len(_fig2_grains_mm(r)), "grain size")


def caption(name: str) -> Callable[[Any], TexSafe]:
    """The manuscript's caption of figure ``name``: its module's words (as the report's), in
    TeX, from the facts the workflow handed over."""
    return lambda r: caption_tex(name, _design(r)["caption_facts"])


def _planes(fits: Any) -> list[tuple[float, float, float]]:
    """(grain, nail diameter, spacing) of every fakir row of the fits, once each."""
    rows = [row for row, f in zip(fits.to_dict("records"), fakir_rows(fits), strict=True) if f]
    return sorted(
        {
            (
                float(r["grain_diameter_mm"]),
                float(r["nail_diameter_mm"]),
                float(r["nail_spacing_mm"]),
            )
            for r in rows
        }
    )


def fakir_planes(r: Any) -> list[tuple[float, float]]:
    """The fakir planes (D, Delta) of the data, the widest spacing first."""
    return sorted({(d, s) for _, d, s in _planes(r.fits)}, key=lambda p: (-p[1], p[0]))


def n_fakir_planes(r: Any) -> int:
    return len(fakir_planes(r))


def design_in_words(r: Any) -> str:
    """'one grain size on the plane without nails and one fakir plane'."""
    grains = {grain_key(g) for g in r.bottom["grain_diameter_mm"]}
    return (
        f"{plural(len(grains), 'grain size')} on the plane without nails and "
        f"{plural(n_fakir_planes(r), 'fakir plane')}"
    )


def fakir_planes_word(r: Any) -> str:
    return number_word(n_fakir_planes(r))


def spacings_mm(r: Any) -> str:
    """The planes' spacings, widest first: '14.14 and 7.07'."""
    return listing(f"{s:.2f}" for _, s in fakir_planes(r)) if fakir_planes(r) else "--"


def per_spacing_slopes(r: Any) -> TexSafe:
    """The lines through the origin of Fig. 5, each with its interval and spacing, in words."""
    entries = sorted(r.collapse.get("per_spacing", []), key=lambda e: -float(e["nail_spacing_mm"]))
    parts = []
    for e in entries:
        ci = e.get("slope_ci95") or [None, None]
        interval = (
            f" [{ci[0]:.3f},\\,{ci[1]:.3f}]" if None not in ci else ""
        )  # as the text's \CI writes it
        parts.append(
            f"{float(e['slope_per_mm']):.3f}\\,mm$^{{-1}}${interval} at "
            f"$\\Delta={float(e['nail_spacing_mm']):.2f}$\\,mm"
        )
    return TexSafe(listing(parts) if parts else "--")
