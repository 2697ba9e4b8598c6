"""Fig. 3: the parameters of eq. (1) against the grain size."""

from . import Figure, series_files


def draw(files, settings):
    from ..fig_parameters import fig3
    from ._read import fits_and_metadata

    return fig3(fits_and_metadata(files)[0])


FIGURE = Figure(
    caption="Fig. 3: (a) tan theta1 and tan theta2, (b) lambda against d_g, start (open) and "
    "stop (filled), with the line lambda = d_g.",
    draw=draw,
    inputs=lambda c: {"fits": series_files(c.series(), "fits.json")},
    paper=True,
)
