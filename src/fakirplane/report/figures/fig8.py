"""Fig. 8: the first forest design scenario of the configuration."""

from ..captions import THETA, Caption, H, Sym, scatter_note, scenario_in_words
from . import Figure, series_files


def _inputs(context):
    # Computed from what the scenario's JSON is made of (not from the JSON), so that an
    # unchanged scenario redraws nothing.
    series = context.forest_reference_series()
    return {"fits": series_files(series, "fits.json"), "summary": "results/collapse.json"}


def _settings(context):
    scenarios = context.config["forest"]["scenarios"]
    if not scenarios:
        return {"scenario": None}
    name = sorted(scenarios)[0]
    collapse = context.config["collapse"]
    return {
        "scenario": {
            "name": name,
            "settings": scenarios[name],
            "reference_grain_mm": context.forest_reference_grain_mm(),
            "alpha": collapse["alpha"],
            "alpha_sd": collapse["alpha_sd"],
        }
    }


def draw(files, settings):
    from ...analysis import forest_scenario
    from ...io.files import read_json
    from ..forest_figure import fig8

    s = settings["scenario"]
    result = forest_scenario(
        s["settings"],
        [read_json(f) for f in files["fits"]],
        read_json(files["summary"]),
        s["reference_grain_mm"],
        s["alpha"],
        s["alpha_sd"],
        where=s["name"],
    )
    return fig8(result)


def caption(facts) -> Caption:
    name = facts["forest_scenario"]
    scenario = (
        [" ", Sym('"', "``"), scenario_in_words(name), Sym('"', "''")]
        if name
        else [" (none configured)"]
    )
    return [
        "Forest scenario", *scenario, ": stability thickness ", H, " against slope angle ",
        THETA, " with and without the forest, for the starting and stopping curves, from ",
        Sym("eqs. (3) and (4)", r"eqs.~(\ref{eq:forest}) and (\ref{eq:fakirlaw})"),
        *scatter_note(facts), ".",
    ]  # fmt: skip


FIGURE = Figure(
    caption=caption,
    draw=draw,
    inputs=_inputs,
    settings=_settings,
    data="FOREST_FIGURE_DATA",
    paper=True,
)
