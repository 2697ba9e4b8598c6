"""Fig. 3: the parameters of eq. (1) against the grain size."""

from ..captions import DG, EQ_LAW, LAMBDA, TAN_THETA1, Caption, Sym
from . import Figure, series_files


def draw(files, settings):
    from ..fig_parameters import fig3
    from ._read import fits_and_metadata

    return fig3(fits_and_metadata(files)[0])


# The same words whatever the data: every grain size's parameters are drawn.
CAPTION: Caption = (
    "Parameters of ", EQ_LAW, " against the grain diameter, open symbols for the starting and "
    "filled symbols for the stopping curve, with 95% intervals. ", Sym("(a) ", "(a)~"),
    TAN_THETA1, " and ", Sym("tan theta2", r"$\tan\ttwo$"), ". ", Sym("(b) ", "(b)~"), LAMBDA,
    ", with the line ", Sym(f"lambda = {DG.plain}", r"$\lambda=\dg$"), ".",
)  # fmt: skip

FIGURE = Figure(
    caption=CAPTION,
    draw=draw,
    inputs=lambda c: {"fits": series_files(c.series(), "fits.json")},
    paper=True,
)
