"""Fig. 5: Delta tan theta1 against the grain size, per nail spacing."""

from ..captions import DELTA, TAN_THETA1, Caption, counted, scatter_note, values_mm
from . import Figure

INPUTS = {"points": "results/tables/collapse_points.csv", "summary": "results/collapse.json"}


def draw(files, settings):
    from ..fig_collapse import fig5
    from ._read import collapse_tables

    return fig5(*collapse_tables(files))


def caption(facts) -> Caption:
    spacings = facts["spacings_mm"]
    return [
        "Increase of ", TAN_THETA1, " caused by the nails, against the grain diameter, for ",
        counted(len(spacings), "spacing"), *values_mm(spacings, DELTA),
        "; open symbols starting, filled symbols stopping. Lines: fits through the origin for "
        "each spacing", *scatter_note(facts), ". Error bars: 95% intervals.",
    ]  # fmt: skip


FIGURE = Figure(
    caption=caption,
    draw=draw,
    inputs=lambda c: INPUTS,
    paper=True,
)
