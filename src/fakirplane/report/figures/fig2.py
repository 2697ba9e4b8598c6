"""Fig. 2: the stability curves of the planes without nails, for the configured grain sizes."""

from ..words import listing
from . import Figure, fits_and_points


def _grains(context):
    return context.fig2_grains_mm()


def draw(files, settings):
    from ..fig_curves import fig2
    from ._read import curve_tables

    return fig2(*curve_tables(files), settings["grains_mm"])


def _caption(context) -> str:
    grains = listing(f"{g:g}" for g in _grains(context))
    return (
        f"Fig. 2: h/d_g against theta without nails for d_g = {grains} mm; open symbols start, "
        "filled stop; dashed and solid lines are the fits of eq. (1)."
    )


FIGURE = Figure(
    caption=_caption,
    draw=draw,
    inputs=lambda c: fits_and_points(c.series_with_grains(_grains(c))),
    settings=lambda c: {"grains_mm": _grains(c), "law": c.config["law"]},
    options={
        "grain_diameters_mm": {
            "type": ["array", "null"],
            "items": {"type": "number", "exclusiveMinimum": 0},
            "minItems": 1,
            "default": None,
            "description": "the grain sizes drawn (mm), each one of the planes without nails; "
            "null: every grain size without nails if at most three, else the smallest, the "
            "middle one and the largest (domain.shown_grains_mm)",
        }
    },
    paper=True,
)
