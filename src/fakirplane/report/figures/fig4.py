"""Fig. 4: the curves of one grain size without nails and on its fakir planes."""

from ..captions import DELTA, EQ_LAW, LAMBDA, MM, THETA1, THETA2, Caption, Sym, counted, values_mm
from . import Figure, fits_and_points


def _grain(context):
    return context.fig4_grain_mm()


def draw(files, settings):
    from ..fig_curves import fig4
    from ._read import curve_tables

    return fig4(*curve_tables(files), settings["grain_mm"])


def caption(facts) -> Caption:
    spacings = facts["fig4_spacings_mm"]
    # one plane is "its fakir plane"; a grain size without any is drawn on its bare plane only
    planes = "its fakir plane" if len(spacings) == 1 else counted(len(spacings), "fakir plane")
    on = [" and on ", planes, *values_mm(spacings, DELTA)] if spacings else []
    grain = f"{facts['fig4_grain_mm']:g}"
    return [
        Sym("(a) ", "(a)~"), "Starting and ", Sym("(b) ", "(b)~"), "stopping points for ",
        Sym(f"d_g = {grain}", f"$\\dg={grain}$"), MM, " on the plane without nails", *on,
        ". Lines: ", EQ_LAW, " with ", THETA2, " and ", LAMBDA, " of the plane without nails "
        "and ", THETA1, " fitted for each plane.",
    ]  # fmt: skip


FIGURE = Figure(
    caption=caption,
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
