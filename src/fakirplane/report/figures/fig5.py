"""Fig. 5: Delta tan theta1 against the grain size, per nail spacing."""

from . import Figure

INPUTS = {"points": "results/tables/collapse_points.csv", "summary": "results/collapse.json"}


def draw(files, settings):
    from ..fig_collapse import fig5
    from ._read import collapse_tables

    return fig5(*collapse_tables(files))


FIGURE = Figure(
    caption="Fig. 5: tan theta1 - tan theta1(inf) against d_g for both nail spacings, with the "
    "per-spacing lines through the origin.",
    draw=draw,
    inputs=lambda c: INPUTS,
    paper=True,
)
