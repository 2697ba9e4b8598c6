"""The residuals of both stability laws on every plane without nails."""

from . import Figure, fits_and_points


def draw(files, settings):
    from ...gather import model_comparison_tables
    from ...io.files import read_json, read_table
    from ..fig_residuals import fig_residuals

    bundles = [read_json(p) for p in files["fits"]]
    by_series = {b["series"]: read_table(p) for b, p in zip(bundles, files["points"], strict=True)}
    return fig_residuals(model_comparison_tables(bundles, by_series)[1])


FIGURE = Figure(
    caption="Residuals (measured minus fitted angle) of both stability laws on every plane "
    "without nails, against the thickness h: a law that misdescribes the data shows a trend "
    "instead of scatter about zero.",
    draw=draw,
    # From the series, as the collapse job gathers them: it can start with the collapse.
    inputs=lambda c: fits_and_points(c.series()),
)
