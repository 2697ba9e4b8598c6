"""Fig. 7: the critical thickness h_c against the forest's density."""

from . import Figure


def draw(files, settings):
    from ...io.files import read_json, read_table
    from ..fig_critical import fig_hc

    return fig_hc(read_table(files["critical"]), read_json(files["summary"]))


FIGURE = Figure(
    caption="Critical thickness h_c/d_g against Delta^2/(D d_g), with the prediction of eq. (6).",
    draw=draw,
    inputs=lambda c: {
        "critical": "results/tables/critical_height.csv",
        "summary": "results/collapse.json",
    },
    settings=lambda c: {"alpha": c.config["collapse"]["alpha"]},
    paper=True,
)
