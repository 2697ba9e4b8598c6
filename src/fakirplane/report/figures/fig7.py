"""Fig. 7: the critical thickness h_c against the forest's density."""

from ..captions import Caption, Sym
from . import Figure


def draw(files, settings):
    from ...io.files import read_json, read_table
    from ..fig_critical import fig_hc

    return fig_hc(read_table(files["critical"]), read_json(files["summary"]))


X = Sym("Delta^2/(D d_g)", r"$\Delta^2/(D\dg)$")
# The same words whatever the data: every grain size, spacing and curve is drawn.
CAPTION: Caption = (
    "Critical thickness ", Sym("h_c/d_g", r"$h_c/\dg$"), " at the crossover of ",
    Sym("eq. (7)", r"eq.~(\ref{eq:hcexact})"), " against ", X, " for every grain size, "
    "spacing and curve, with 95% intervals (a bar reaching the edge: that bound is not "
    "reached). Triangles on the lower edge mark the combinations without crossover. Line: the "
    "scaling of ", Sym("eq. (6)", r"eq.~(\ref{eq:hc})"), ", ",
    Sym("h_c/d_g = k Delta^2/(D d_g)", r"$h_c/\dg=k\,\Delta^2/(D\dg)$"), ", for the median ",
    Sym("k = (tan theta2 - tan theta1)/alpha", r"$k=(\tan\ttwo-\tan\tone)/\alpha$"), ".",
)  # fmt: skip

FIGURE = Figure(
    caption=CAPTION,
    draw=draw,
    inputs=lambda c: {
        "critical": "results/tables/critical_height.csv",
        "summary": "results/collapse.json",
    },
    settings=lambda c: {"alpha": c.config["collapse"]["alpha"]},
    paper=True,
)
