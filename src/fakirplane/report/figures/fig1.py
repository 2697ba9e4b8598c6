"""Fig. 1: the set-up, drawn from the configured geometry."""

from . import Figure


def draw(files, settings):
    from ..fig_setup import fig1

    return fig1(settings["geometry"])


FIGURE = Figure(
    caption="Fig. 1: (a) the tilted plane and the notations; (b) top view of the square nail "
    "lattice, drawn from the configured geometry.",
    draw=draw,
    settings=lambda c: {"geometry": c.config["figures"]["schematic"]},
    paper=True,
)
