"""Fig. 6: the collapse of Delta tan theta1 onto D d_g / Delta^2."""

from . import Figure
from .fig5 import INPUTS


def draw(files, settings):
    from ..fig_collapse import fig6
    from ._read import collapse_tables

    return fig6(*collapse_tables(files))


FIGURE = Figure(
    caption=lambda c: (
        "Fig. 6: tan theta1 - tan theta1(inf) against D d_g / Delta^2, with the "
        f"collapse line and its 95% band.{c.few_planes_note()}"
    ),
    draw=draw,
    inputs=lambda c: INPUTS,
    paper=True,
)
