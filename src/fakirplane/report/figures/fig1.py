"""Fig. 1: the set-up, drawn from the configured geometry."""

from ..captions import DELTA, THETA, Caption, H, Sym
from . import Figure


def draw(files, settings):
    from ..fig_setup import fig1

    return fig1(settings["geometry"])


# The same words whatever the data: the set-up is drawn from the configured geometry.
CAPTION: Caption = (
    "Left: the inclined plane, the layer of thickness ", H, " at angle ", THETA, ", and the "
    "collected outflow. Right: top view of the square nail lattice of diameter ",
    Sym("D", "$D$"), " and spacing ", DELTA, ". Drawn from the configured geometry.",
)  # fmt: skip

FIGURE = Figure(
    caption=CAPTION,
    draw=draw,
    settings=lambda c: {"geometry": c.options("fig1")},
    options={
        "plane_length_mm": {"type": "number", "exclusiveMinimum": 0, "default": 300},
        "plane_width_mm": {"type": "number", "exclusiveMinimum": 0, "default": 180},
        "nail_diameter_mm": {"type": "number", "exclusiveMinimum": 0, "default": 2.0},
        # sqrt(50) mm: the paper's plane of D = 2 mm at Delta/D = 3.5
        "nail_spacing_mm": {"type": "number", "exclusiveMinimum": 0, "default": 7.0710678},
        "nail_height_mm": {"type": "number", "exclusiveMinimum": 0, "default": 35},
        "tilt_deg": {"type": "number", "minimum": 0, "exclusiveMaximum": 90, "default": 25},
    },
    paper=True,
)
