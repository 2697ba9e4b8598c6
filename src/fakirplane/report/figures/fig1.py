"""Fig. 1: the set-up, drawn from the configured geometry."""

from . import Figure


def draw(files, settings):
    from ..fig_setup import fig1

    return fig1(settings["geometry"])


FIGURE = Figure(
    caption="Fig. 1: (a) the tilted plane and the notations; (b) top view of the square nail "
    "lattice, drawn from the configured geometry.",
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
