"""Fig. 6: the collapse of Delta tan theta1 onto D d_g / Delta^2."""

from ..captions import Caption, Sym, scatter_note
from . import Figure
from .fig5 import INPUTS


def draw(files, settings):
    from ..fig_collapse import fig6
    from ._read import collapse_tables

    return fig6(*collapse_tables(files))


def caption(facts) -> Caption:
    return [
        "The data of ", Sym("Fig. 5", r"fig.~\ref{fig:dtan}"), " against ",
        Sym("D d_g / Delta^2", r"$D\dg/\Delta^2$"), ". Line: generalised least squares through "
        "the origin with the scatter of the planes about it, and its 95% band",
        *scatter_note(facts), ".",
    ]  # fmt: skip


FIGURE = Figure(
    caption=caption,
    draw=draw,
    inputs=lambda c: INPUTS,
    paper=True,
)
