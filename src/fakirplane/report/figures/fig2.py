"""Fig. 2: the stability curves of the planes without nails, for the configured grain sizes."""

from ..captions import EQ_LAW, MM, THETA, Caption, H, Sym, listed
from . import Figure, fits_and_points


def _grains(context):
    return context.fig2_grains_mm()


def draw(files, settings):
    from ..fig_curves import fig2
    from ._read import curve_tables

    return fig2(*curve_tables(files), settings["grains_mm"])


def caption(facts) -> Caption:
    grains = [f"{g:g}" for g in facts["fig2_grains_mm"]]
    return [
        "Dimensionless thickness ", Sym("h/d_g", r"$h/\dg$"), " against the angle ", THETA,
        " on the plane without nails for ",
        *listed([Sym(f"d_g = {grains[0]}", f"$\\dg={grains[0]}$"), *grains[1:]]), MM,
        ". Open symbols: starting points; filled symbols: stopping points. Dashed and solid "
        "lines: fits of ", EQ_LAW, " to the starting and stopping points. Error bars: 95% "
        "intervals of ", H, ".",
    ]  # fmt: skip


FIGURE = Figure(
    caption=caption,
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
