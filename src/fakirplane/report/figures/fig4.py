"""Fig. 4: the curves of one grain size without nails and on its fakir planes."""

from ..words import listing, plural
from . import Figure, fits_and_points


def _grain(context):
    return context.fig4_grain_mm()


def draw(files, settings):
    from ..fig_curves import fig4
    from ._read import curve_tables

    return fig4(*curve_tables(files), settings["grain_mm"])


def _caption(context) -> str:
    planes = context.fakir_planes(_grain(context))
    spacings = listing(f"{p.nail_spacing_mm:.3g}" for p in planes) if planes else ""
    on = f"on its {plural(len(planes), 'fakir plane')} (Delta = {spacings} mm)" if planes else ""
    return (
        f"Fig. 4: (a) starting and (b) stopping curves of d_g = {_grain(context):g} mm on the "
        f"plane without nails and {on}, with the fits (theta1 free, theta2 and lambda held)."
    )


FIGURE = Figure(
    caption=_caption,
    draw=draw,
    inputs=lambda c: fits_and_points(c.series_with_grains([_grain(c)])),
    settings=lambda c: {"grain_mm": _grain(c), "law": c.config["law"]},
    options={
        "grain_diameter_mm": {
            "type": ["number", "null"],
            "exclusiveMinimum": 0,
            "default": None,
            "description": "the grain size drawn (mm), on its plane without nails and its "
            "fakir planes; null: the grain size without nails with the most fakir planes "
            "(domain.shown_grain_mm)",
        }
    },
    paper=True,
)
