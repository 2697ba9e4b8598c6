"""Fig. 5: Delta tan theta1 against the grain size, per nail spacing."""

from ..words import listing, plural
from . import Figure

INPUTS = {"points": "results/tables/collapse_points.csv", "summary": "results/collapse.json"}


def draw(files, settings):
    from ..fig_collapse import fig5
    from ._read import collapse_tables

    return fig5(*collapse_tables(files))


def _caption(context) -> str:
    spacings = sorted({p.nail_spacing_mm for p in context.fakir_planes()}, reverse=True)
    return (
        "Fig. 5: tan theta1 - tan theta1(inf) against d_g for the "
        f"{plural(len(spacings), 'nail spacing')} (Delta = "
        f"{listing(f'{s:.3g}' for s in spacings)} mm), with the per-spacing lines through the "
        f"origin.{context.few_planes_note()}"
    )


FIGURE = Figure(
    caption=_caption,
    draw=draw,
    inputs=lambda c: INPUTS,
    paper=True,
)
