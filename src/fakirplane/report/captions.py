"""The words of a caption, written once and rendered for the report and for the manuscript.

Every figure of the manuscript declares its caption in its module as a :data:`Caption`: a
sequence of parts, each a plain string (the same words in both renderings, escaped for TeX) or
a :class:`Sym` (a symbol, a cross-reference or a TeX spacing, which is written differently in
each).  Figs. 1, 3 and 7 say the same whatever the data and declare the parts themselves; a
caption that states what its figure draws of the data (Figs. 2, 4, 5, 6 and 8) is a function
of the facts of the data (``figures.Context.caption_facts``) returning them.
:func:`plain_text` gives the report's caption (``figures.caption_of``), :func:`latex` the
manuscript's (``\\FigOneCaption`` and so on in results/tex/macros.tex, report.design_macros),
from the same parts and the same facts, so the two captions cannot say different things.

Light on purpose (no imports at module level beyond the count rule and the domain's few-planes
caveat): the workflow reads the figure captions while it builds its graph.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from ..domain import MIN_PLANES_FOR_SCATTER, scatter_caveat
from ..words import plural


@dataclass(frozen=True)
class Sym:
    """A part written differently in plain text and in TeX (``tex`` is written as is)."""

    plain: str
    tex: str


Caption = Sequence["str | Sym"]

# The symbols and references the captions share.
DG = Sym("d_g", r"$\dg$")
DELTA = Sym("Delta", r"$\Delta$")
THETA = Sym("theta", r"$\theta$")
TAN_THETA1 = Sym("tan theta1", r"$\tan\tone$")
THETA1 = Sym("theta1", r"$\tone$")
THETA2 = Sym("theta2", r"$\ttwo$")
LAMBDA = Sym("lambda", r"$\lambda$")
H = Sym("h", "$h$")
MM = Sym(" mm", r"\,mm")
EQ_LAW = Sym("eq. (1)", r"eq.~(\ref{eq:law})")


def plain_text(caption: Caption) -> str:
    """The caption as the report writes it."""
    return "".join(p.plain if isinstance(p, Sym) else p for p in caption)


def _escape_keeping_spaces(text: str) -> str:
    from .latex import tex_escape

    core = text.strip()
    if not core:
        return " " if text else ""
    # tex_escape trims a value; the spaces between this part and its neighbours are kept
    lead = " " if text[0].isspace() else ""
    trail = " " if text[-1].isspace() else ""
    return f"{lead}{tex_escape(core)}{trail}"


def latex(caption: Caption):
    """The caption as TeX (a report.latex.TexSafe): words escaped, symbols as written."""
    from .latex import TexSafe

    return TexSafe(
        "".join(p.tex if isinstance(p, Sym) else _escape_keeping_spaces(p) for p in caption)
    )


def scatter_note(facts: Mapping) -> list[str | Sym]:
    """After a sentence quoting the collapse: nothing where the planes' scatter can be
    estimated, else a parenthesis saying that it is unknown (domain.scatter_caveat)."""
    n = int(facts["n_collapse_planes"])
    caveat = scatter_caveat({"scatter_estimated": n >= MIN_PLANES_FOR_SCATTER, "n_planes": n})
    return [f" ({caveat})"] if caveat else []


def listed(items: Sequence[str | Sym]) -> list[str | Sym]:
    """'a', 'a and b', 'a, b and c' of caption parts (words.listing of strings)."""
    out: list[str | Sym] = []
    for i, item in enumerate(items):
        if i:
            out.append(" and " if i == len(items) - 1 else ", ")
        out.append(item)
    return out


def values_mm(values: Iterable[float], symbol: Sym, digits: int = 2) -> list[str | Sym]:
    """'(Delta = 14.14 and 7.07 mm)', the values in the given order ('$\\Delta=14.14$, 7.07')."""
    first, *rest = [f"{v:.{digits}f}" for v in values]
    math = Sym(f"{symbol.plain} = {first}", f"{symbol.tex[:-1]}={first}$")
    return [" (", *listed([math, *rest]), MM, ")"]


def scenario_in_words(name: str) -> str:
    """A forest scenario's name as the text writes it: 'trunks rocks' for trunks_rocks."""
    return name.replace("_", " ")


def counted(n: int, noun: str) -> str:
    """'the spacing' for one, 'the two spacings' for more (a caption names what it draws)."""
    return f"the {noun}" if n == 1 else f"the {plural(n, noun)}"


__all__ = [
    "Sym",
    "Caption",
    "plain_text",
    "latex",
    "scatter_note",
    "listed",
    "values_mm",
    "counted",
    "scenario_in_words",
]
