"""The one registry of the numbers the manuscript quotes, and the file that defines them.

Each macro is one entry: its key, TeX name, meaning, format and the function computing it.

The manuscript uses ``\\CollapseSlope`` and so on, defined in ``results/tex/macros.tex``;
:data:`MACROS` is the only list of them.  :func:`manuscript_values` computes every value from the
results, :func:`render_macros` writes them, each in its macro's format, sorted by name.  A value
of None means "not measured" and prints "--"; NaN means "not identified" and prints "n.i.".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from ..domain import bottom_rows, grain_key, same_grain, scatter_caveat
from ..io.files import nan_if_none
from ..study.plan import ESTIMATOR_MEASURES, estimator_key
from ..words import plural
from . import design_macros as dm
from .captions import scenario_in_words
from .figures import shared_captions
from .latex import TexSafe, as_bool, render_template, tex_escape
from .macro_kinds import INTEGER, TEXT, Format, Macro, fixed, registry, significant

__all__ = [
    "Format",
    "fixed",
    "significant",
    "TEXT",
    "INTEGER",
    "Macro",
    "Results",
    "registry",
    "MACROS",
    "manuscript_values",
    "render_macros",
]


@dataclass(frozen=True, eq=False)
class Results:
    """Everything the macros are computed from, with the views several macros share."""

    fits: pd.DataFrame
    collapse: Mapping
    critical: pd.DataFrame
    validation: pd.DataFrame
    model_comparison: pd.DataFrame
    two_stage: Mapping  # the paper's collapse (results/collapse_two_stage.json)
    datasets: pd.DataFrame
    published: Mapping  # config/published.yaml
    forest_results: Mapping[str, Mapping]  # scenario name -> results/forest/<name>.json
    settings: Mapping  # config values and the software version
    study: Mapping  # the committed study numbers (fakirplane.study.plan.manuscript_values)

    @cached_property
    def bottom(self) -> pd.DataFrame:
        """The fits on planes without nails."""
        return bottom_rows(self.fits)

    def bottom_tan(self, column: str) -> np.ndarray:
        return np.tan(np.radians(self.bottom[column].to_numpy(float)))

    def start_minus_stop(self, column: str) -> float:
        """Mean over grain sizes of start minus stop of a parameter, without nails."""
        wide = self.bottom.pivot_table(index="grain_diameter_mm", columns="curve", values=column)
        return float((wide["start"] - wide["stop"]).mean())

    def spacing(self, which: str) -> Mapping:
        """The per-spacing collapse entry of the "wide" (largest) or "dense" (smallest) spacing."""
        entries = sorted(self.collapse.get("per_spacing", []), key=lambda e: e["nail_spacing_mm"])
        if not entries:
            return {"nail_spacing_mm": math.nan, "slope_per_mm": math.nan, "slope_ci95": None}
        return entries[-1] if which == "wide" else entries[0]

    @property
    def power_law(self) -> Mapping:
        return self.collapse.get("power_law", {})

    @cached_property
    def preferred(self) -> pd.DataFrame:
        """The rows of the model comparison whose law is preferred."""
        return self.model_comparison[self.model_comparison["preferred"].astype(bool)]

    def sigma(self, curve: str) -> np.ndarray:
        """The likelihood's angle scatter of each series for one curve (deg)."""
        rows = self.bottom[self.bottom["curve"] == curve]
        return rows["residual_sd_deg"].to_numpy(float)

    @cached_property
    def grains(self) -> np.ndarray:
        return self.datasets["grain_diameter_mm"].to_numpy(float)

    @cached_property
    def crossing(self) -> pd.DataFrame:
        """The rows of the critical-height table with a crossover (eq. 5 has a solution)."""
        return self.critical[self.critical["crossover"].map(as_bool).astype(bool)]

    @cached_property
    def hc_over_dg(self) -> np.ndarray:
        """The exact h_c/d_g where there is a crossover."""
        hc = self.crossing["h_c_over_d"].to_numpy(float)
        return hc if len(hc) else np.array([math.nan])

    @cached_property
    def hc_scaling_ratio(self) -> np.ndarray:
        """Eq. (6), the scaling, over the exact crossover, where both exist."""
        ratio = (self.crossing["h_c_scaling_over_d"] / self.crossing["h_c_over_d"]).to_numpy(float)
        return ratio if len(ratio) else np.array([math.nan])

    @property
    def no_crossover_cases(self) -> str:
        """The (grain size, spacing) without crossover, and for which curves, in words."""
        rest = self.critical[~self.critical.index.isin(self.crossing.index)]
        groups = rest.groupby(["grain_diameter_mm", "nail_spacing_mm"], sort=True)["curve"]
        parts = []
        for (grain, spacing), curves in groups:
            which = sorted(set(curves))
            said = "both curves" if len(which) > 1 else f"the {which[0]} curve"
            parts.append(f"grains of {grain:g} mm on the {spacing:.2f} mm lattice ({said})")
        return "; ".join(parts)

    def published_value(self, quantity: str) -> float:
        for entry in self.published.get("quantities", []):
            if entry["quantity"] == quantity:
                return float(entry["value"])
        return math.nan

    @property
    def scenario_name(self) -> str:
        """The forest scenario the text shows: the first by name."""
        return sorted(self.forest_results)[0] if self.forest_results else ""

    @property
    def scenario(self) -> Mapping:
        return self.forest_results.get(self.scenario_name, {})

    @property
    def forest_start(self) -> Mapping:
        return self.scenario.get("curves", {}).get("start", {})


# --------------------------------------------------------------------------------------------
# The registry
# --------------------------------------------------------------------------------------------


def _lo(pair: Any) -> float:
    """Lower bound of a [lo, hi] interval from a JSON result (None -> NaN)."""
    return nan_if_none((pair or [None, None])[0])


def _hi(pair: Any) -> float:
    return nan_if_none((pair or [None, None])[1])


def _n_grain_sizes(grains: np.ndarray) -> int:
    ordered = sorted(float(g) for g in grains)
    return sum(1 for i, g in enumerate(ordered) if i == 0 or not same_grain(ordered[i - 1], g))


def _replicates_range(r: Results) -> str | None:
    """'200', or '100 to 200': the estimator study's replicates a design (None without it)."""
    values = r.study["values"]
    fewest, most = values["estimators_n_replicates"], values["estimators_n_replicates_max"]
    if fewest is None or most is None:
        return None
    return f"{fewest:.0f}" if fewest == most else f"{fewest:.0f} to {most:.0f}"


def _forest_caveat(r: Results) -> str:
    """The calculator's reasons as sentences (the manuscript goes on with a new one)."""
    reasons = r.scenario.get("extrapolation_reasons") or [
        "every ratio of this scenario lies within the ranges the experiments covered"
    ]
    return " ".join(reason if reason.endswith(".") else f"{reason}." for reason in reasons)


def _influence_note(r: Results) -> str:
    """The planes and points above their influence thresholds, in a sentence each; empty when
    none is (the text then says nothing)."""
    threshold = nan_if_none(r.collapse.get("plane_influence_threshold_sd"))
    named = set(r.collapse.get("influential_planes") or [])
    entries = [e for e in r.collapse.get("leave_one_plane_out") or [] if e["dataset"] in named]
    entries.sort(key=lambda e: (-abs(e["slope_change_sd"]), e["dataset"]))
    parts = []
    if entries:
        moves = "; ".join(
            f"plane {e['dataset']}, by {e['slope_change_sd']:+.2f} sd" for e in entries
        )
        parts.append(
            f"Left out of the collapse, one plane at a time, these planes move its slope by more "
            f"than {threshold:g} times its sd: {moves}."
        )
    column = r.fits.get("influential_points")
    if column is not None:
        rows = r.fits[column.fillna("").astype(str) != ""]
        if len(rows):
            points = "; ".join(
                f"{row['dataset']} ({row['curve']}): {row['influential_points']}"
                for row in rows.to_dict("records")
            )
            parts.append(
                "Left out of the likelihood, these points move their curve's theta1 by more than "
                f"its sd: {points}."
            )
    return " ".join(parts)


def _detection_qc_note(r: Results) -> str:
    """A sentence naming each fit group whose detection QC failed, with its reasons (fits.csv's
    ``detection_qc``); empty when every traces dataset passed or none is traces."""
    if "detection_qc" not in r.fits:
        return ""
    failed = r.fits[r.fits["detection_qc"].astype(str) == "fail"]
    failed = failed.drop_duplicates("dataset").sort_values("dataset", kind="mergesort")
    if failed.empty:
        return ""
    named = "; ".join(
        f"{row['dataset']} ({row['detection_qc_reasons']})" for row in failed.to_dict("records")
    )
    return (
        "The avalanches detected in the balance traces of these datasets fail the check of "
        f"their detection, and their fits are made from them nonetheless: {named}."
    )


def _curve_shares(r: Results) -> list[float]:
    """The likelihood's estimated contamination share of each (grain size, curve): one share per
    curve of a series, carried on every plane's fits row (the first row's is taken)."""
    if "contamination_share" not in r.fits:
        return []
    shares = r.fits.assign(grain=grain_key(r.fits["grain_diameter_mm"]))
    first = shares.drop_duplicates(["grain", "curve"])["contamination_share"]
    return [float(v) for v in first.astype(float) if math.isfinite(float(v))]


def _scatter_note(r: Results) -> str:
    """After the collapse slope's interval: nothing where the planes' scatter was estimated,
    else a parenthesis saying that it is unknown (domain.scatter_caveat)."""
    caveat = scatter_caveat(r.collapse)
    # escaped here, the space kept: a TEXT value is stripped, which would glue it to the "]"
    return TexSafe(f" ({tex_escape(caveat)})") if caveat else ""


def _forest_input(name: str) -> Callable[[Results], float]:
    return lambda r: float(r.scenario["inputs"][name])


def _forest_start(name: str) -> Callable[[Results], float]:
    # JSON writes a value that is not a number (no crossover, no h_c) as null.
    return lambda r: nan_if_none(r.forest_start.get(name))


_ENTRIES = [
    # data
    Macro("software_version", "fakirplane version that produced the results", TEXT,
          lambda r: r.settings["software_version"]),
    Macro("n_datasets", "number of datasets analysed", INTEGER, lambda r: len(r.datasets)),
    Macro("n_grain_sizes", "number of distinct grain diameters", INTEGER,
          lambda r: _n_grain_sizes(r.grains)),
    Macro("grain_min_mm", "smallest grain diameter, mm", fixed(2), lambda r: r.grains.min()),
    Macro("grain_max_mm", "largest grain diameter, mm", fixed(2), lambda r: r.grains.max()),
    Macro("n_runs", "total number of runs over all datasets", INTEGER,
          lambda r: r.fits.loc[r.fits["curve"] == "start", "n_runs"].fillna(0).sum()),
    Macro("n_points", "total number of (h, theta) points, start and stop", INTEGER,
          lambda r: r.fits["n_points"].sum()),
    Macro("uncertainty_method", "method behind the confidence intervals, e.g. covariance", TEXT,
          lambda r: r.settings["uncertainty_method"]),
    # planes without nails
    Macro("tan_theta1_min", "smallest tan(theta1) over the fits without nails", fixed(2),
          lambda r: np.nanmin(r.bottom_tan("theta1_deg"))),
    Macro("tan_theta1_max", "largest tan(theta1) over the fits without nails", fixed(2),
          lambda r: np.nanmax(r.bottom_tan("theta1_deg"))),
    Macro("tan_theta2_min", "smallest tan(theta2) over the fits without nails", fixed(2),
          lambda r: np.nanmin(r.bottom_tan("theta2_deg"))),
    Macro("tan_theta2_max", "largest tan(theta2) over the fits without nails", fixed(2),
          lambda r: np.nanmax(r.bottom_tan("theta2_deg"))),
    Macro("theta1_start_minus_stop_deg", "mean theta1(start) - theta1(stop) over grain sizes, deg",
          fixed(1), lambda r: r.start_minus_stop("theta1_deg")),
    Macro("theta2_start_minus_stop_deg", "mean theta2(start) - theta2(stop) over grain sizes, deg",
          fixed(1), lambda r: r.start_minus_stop("theta2_deg")),
    Macro("lambda_over_dg_mean", "mean lambda/d_g over the fits without nails", fixed(2),
          lambda r: (r.bottom["lambda_mm"] / r.bottom["grain_diameter_mm"]).mean()),
    # planes with nails and the collapse
    Macro("collapse_slope", "slope of Delta tan theta1 against D d_g/Delta^2 (fig. 6)", fixed(2),
          lambda r: float(r.collapse["slope"])),
    Macro("collapse_slope_ci_lo", "lower 95% bound of collapse_slope", fixed(2),
          lambda r: _lo(r.collapse.get("slope_ci95"))),
    Macro("collapse_slope_ci_hi", "upper 95% bound of collapse_slope", fixed(2),
          lambda r: _hi(r.collapse.get("slope_ci95"))),
    Macro("published_collapse_slope", "the paper's collapse slope (5.5)", fixed(1),
          lambda r: r.published_value("collapse_slope")),
    Macro("spacing_wide_mm", "the larger nail spacing, mm (paper: 10 sqrt 2)", fixed(2),
          lambda r: float(r.spacing("wide")["nail_spacing_mm"])),
    Macro("slope_wide_per_mm", "slope of Delta tan theta1 against d_g at the larger spacing, 1/mm",
          fixed(3), lambda r: float(r.spacing("wide")["slope_per_mm"])),
    Macro("slope_wide_ci_lo", "lower 95% bound of slope_wide_per_mm", fixed(3),
          lambda r: _lo(r.spacing("wide").get("slope_ci95"))),
    Macro("slope_wide_ci_hi", "upper 95% bound of slope_wide_per_mm", fixed(3),
          lambda r: _hi(r.spacing("wide").get("slope_ci95"))),
    Macro("published_slope_wide_per_mm", "the paper's slope at the larger spacing (0.07)",
          fixed(2), lambda r: r.published_value("slope_vs_dg_spacing14")),
    Macro("spacing_dense_mm", "the smaller nail spacing, mm (paper: 5 sqrt 2)", fixed(2),
          lambda r: float(r.spacing("dense")["nail_spacing_mm"])),
    Macro("slope_dense_per_mm", "slope of Delta tan theta1 against d_g at the smaller spacing, "
          "1/mm", fixed(3), lambda r: float(r.spacing("dense")["slope_per_mm"])),
    Macro("slope_dense_ci_lo", "lower 95% bound of slope_dense_per_mm", fixed(3),
          lambda r: _lo(r.spacing("dense").get("slope_ci95"))),
    Macro("slope_dense_ci_hi", "upper 95% bound of slope_dense_per_mm", fixed(3),
          lambda r: _hi(r.spacing("dense").get("slope_ci95"))),
    Macro("published_slope_dense_per_mm", "the paper's slope at the smaller spacing (0.22)",
          fixed(2), lambda r: r.published_value("slope_vs_dg_spacing7")),
    Macro("alpha", "drag coefficient alpha used for h_s (Albert et al.: 5)", fixed(1),
          lambda r: float(r.settings["alpha"])),
    Macro("alpha_sd", "its standard uncertainty (1)", fixed(1),
          lambda r: float(r.settings["alpha_sd"])),
    Macro("hs_over_dg", "h_s/d_g = collapse_slope / alpha", fixed(2),
          lambda r: float(r.collapse["h_s_over_d"])),
    Macro("hs_over_dg_ci_lo", "lower 95% bound of hs_over_dg", fixed(2),
          lambda r: _lo(r.collapse.get("h_s_over_d_ci95"))),
    Macro("hs_over_dg_ci_hi", "upper 95% bound of hs_over_dg", fixed(2),
          lambda r: _hi(r.collapse.get("h_s_over_d_ci95"))),
    # what the reproduction adds
    Macro("n_validated", "number of published values checked", INTEGER,
          lambda r: len(r.validation)),
    Macro("n_validated_own", "number of the numbers of the project's own validation file checked",
          INTEGER, lambda r: len(r.validation)),
    Macro("n_validated_pass", "how many of them are within tolerance", INTEGER,
          lambda r: r.validation["pass"].astype(bool).sum()),
    Macro("n_model_comparisons", "number of (dataset, curve) pairs compared", INTEGER,
          lambda r: len(r.preferred)),
    Macro("n_prefer_hyperbolic", "pairs where the 1/(1+h/lambda) law is preferred", INTEGER,
          lambda r: (r.preferred["law"] == "hyperbolic").sum()),
    Macro("n_prefer_exponential", "pairs where the exp(-h/lambda) law is preferred", INTEGER,
          lambda r: (r.preferred["law"] == "exponential").sum()),
    Macro("collapse_tau", "scatter tau of the fakir planes about the collapse line (tan theta1)",
          fixed(4), lambda r: nan_if_none(r.collapse.get("tau"))),
    Macro("collapse_tau_ci_lo", "lower 95% bound of collapse_tau (REML profile)", fixed(4),
          lambda r: _lo(r.collapse.get("tau_ci95"))),
    Macro("collapse_tau_ci_hi", "upper 95% bound of collapse_tau (REML profile)", fixed(4),
          lambda r: _hi(r.collapse.get("tau_ci95"))),
    Macro("collapse_scatter_note", "after the slope's interval: the planes' scatter unknown, "
          "or nothing", TEXT, _scatter_note),
    Macro("collapse_rho", "correlation of a plane's start and stop offsets from the line (REML)",
          fixed(2), lambda r: nan_if_none(r.collapse.get("rho"))),
    Macro("collapse_n_planes", "fakir planes in the collapse", INTEGER,
          lambda r: r.collapse.get("n_planes", 0)),
    Macro("influence_note", "the planes and points above their influence thresholds, in words "
          "(empty when none)", TEXT, _influence_note),
    Macro("detection_qc_note", "the datasets given as traces whose detection QC failed, with "
          "why, in a sentence (empty when none)", TEXT, _detection_qc_note),
    Macro("n_series_curves", "number of (grain size, curve) pairs fitted by the likelihood",
          INTEGER, lambda r: len(_curve_shares(r))),
    Macro("n_contaminated_curves", "(grain size, curve) pairs whose estimated share of "
          "contaminated points is above 0", INTEGER,
          lambda r: sum(v > 0 for v in _curve_shares(r))),
    Macro("contamination_share_max", "largest estimated share of contaminated points of a "
          "(grain size, curve)", fixed(3), lambda r: max(_curve_shares(r), default=math.nan)),
    Macro("two_stage_slope", "collapse slope by the paper's two-stage procedure", fixed(2),
          lambda r: nan_if_none(r.two_stage.get("slope"))),
    Macro("two_stage_slope_ci_lo", "lower 95% bound of two_stage_slope", fixed(2),
          lambda r: _lo(r.two_stage.get("slope_ci95"))),
    Macro("two_stage_slope_ci_hi", "upper 95% bound of two_stage_slope", fixed(2),
          lambda r: _hi(r.two_stage.get("slope_ci95"))),
    Macro("sigma_start_min", "smallest start-angle scatter of a series (likelihood), deg",
          fixed(2), lambda r: np.nanmin(r.sigma("start"))),
    Macro("sigma_start_max", "largest start-angle scatter of a series, deg", fixed(2),
          lambda r: np.nanmax(r.sigma("start"))),
    Macro("sigma_stop_min", "smallest stop-angle scatter of a series, deg", fixed(2),
          lambda r: np.nanmin(r.sigma("stop"))),
    Macro("sigma_stop_max", "largest stop-angle scatter of a series, deg", fixed(2),
          lambda r: np.nanmax(r.sigma("stop"))),
    Macro("estimators_n_designs", "designs of the estimator study", fixed(0),
          lambda r: r.study["values"]["estimators_n_designs"]),
    Macro("estimators_replicates", "the study's replicates a design in words: one count where "
          "every design has as many, else 'fewest to most'", TEXT, _replicates_range),
    *(
        Macro(
            estimator_key(*m),
            f"{m[5]} of {m[3]} {m[4]} by {m[1]} ({m[2]}), estimator study, design {m[0]}",
            fixed(4 if m[3] == "packing_rel_sd" else 3) if m[5] == "bias" else fixed(2),
            (lambda key: lambda r: r.study["values"][key])(estimator_key(*m)),
        )
        for m in ESTIMATOR_MEASURES
    ),
    Macro("beta", "exponent of Delta tan theta1 = k (D d_g/Delta^2)^beta", fixed(2),
          lambda r: nan_if_none(r.power_law.get("beta"))),
    Macro("beta_ci_lo", "lower 95% bound of beta", fixed(2),
          lambda r: _lo(r.power_law.get("beta_ci95"))),
    Macro("beta_ci_hi", "upper 95% bound of beta", fixed(2),
          lambda r: _hi(r.power_law.get("beta_ci95"))),
    Macro("n_hc_cases", "number of (d_g, Delta, curve) on fakir planes", INTEGER,
          lambda r: len(r.critical)),
    Macro("n_hc_crossover", "how many of them have a crossover (eq. 5)", INTEGER,
          lambda r: len(r.crossing)),
    Macro("n_hc_no_crossover", "how many have none: the forest term wins at every h", INTEGER,
          lambda r: len(r.critical) - len(r.crossing)),
    Macro("hc_no_crossover_cases", "the (d_g, Delta) without crossover, in words", TEXT,
          lambda r: r.no_crossover_cases),
    Macro("hc_over_dg_min", "smallest exact h_c/d_g (eq. 5) over the crossovers",
          significant(3), lambda r: np.nanmin(r.hc_over_dg)),
    Macro("hc_over_dg_max", "largest exact h_c/d_g (eq. 5) over the crossovers",
          significant(3), lambda r: np.nanmax(r.hc_over_dg)),
    Macro("hc_scaling_ratio_min", "smallest eq. (6) scaling over the exact h_c", significant(2),
          lambda r: np.nanmin(r.hc_scaling_ratio)),
    Macro("hc_scaling_ratio_max", "largest eq. (6) scaling over the exact h_c", significant(2),
          lambda r: np.nanmax(r.hc_scaling_ratio)),
    # one forest scenario (start curve)
    Macro("forest_scenario", "name of the scenario shown", TEXT,
          lambda r: scenario_in_words(r.scenario_name)),
    Macro("forest_obstacle_diameter_mm", "trunk diameter D, mm", fixed(0),
          _forest_input("obstacle_diameter_mm")),
    Macro("forest_spacing_mm", "trunk spacing Delta, mm", fixed(0), _forest_input("spacing_mm")),
    Macro("forest_grain_diameter_mm", "grain (rock) size d_g, mm", fixed(0),
          _forest_input("grain_diameter_mm")),
    Macro("forest_theta1_deg", "theta1 with the forest, start curve, deg", fixed(2),
          _forest_start("theta1_forest_deg")),
    Macro("forest_delta_theta1_deg", "shift of theta1 by the forest, start curve, deg", fixed(2),
          _forest_start("delta_theta1_deg")),
    Macro("forest_delta_theta1_ci_lo", "lower 95% bound of forest_delta_theta1_deg", fixed(2),
          lambda r: _lo(r.forest_start.get("delta_theta1_ci95_deg"))),
    Macro("forest_delta_theta1_ci_hi", "upper 95% bound of forest_delta_theta1_deg", fixed(2),
          lambda r: _hi(r.forest_start.get("delta_theta1_ci95_deg"))),
    Macro("forest_crossover", "1 if the start curve has a crossover (eq. 5), else 0", INTEGER,
          lambda r: int(bool(r.forest_start.get("crossover", False)))),
    Macro("forest_h_c_mm", "exact critical thickness h_c (eq. 5), start curve, mm",
          significant(3), _forest_start("h_c_eq5_mm")),
    Macro("forest_h_c_scaling_mm", "h_c of the eq. (6) scaling, start curve, mm", significant(3),
          _forest_start("h_c_eq6_mm")),
    Macro("forest_caveat", "the calculator's warning on extrapolation, in words", TEXT,
          _forest_caveat),
    # the design the data have: which sentences apply (report.design_macros)
    Macro("compares_with_paper", "1 if the run compares with the paper's published values, else 0",
          INTEGER, dm.compares_with_paper),
    Macro("has_validation_table", "1 if the run compares with a validation file, the paper's "
          "or its own, else 0", INTEGER, dm.has_validation_table),
    Macro("validation_file", "the project's own validation file ('' for the paper's)", TEXT,
          dm.validation_file),
    Macro("paper_design", "1 if every dataset is of the paper's design, else 0", INTEGER,
          dm.paper_design),
    Macro("synthetic_logs", "1 if every dataset was written by a simulator, else 0", INTEGER,
          dm.synthetic_logs),
    Macro("bundled_logs", "1 for the bundled logs: simulated, of the paper's design", INTEGER,
          dm.bundled_logs),
    Macro("scatter_estimated", "0 where too few planes left the planes' scatter unknown",
          INTEGER, dm.scatter_estimated),
    Macro("fig2_as_paper", "1 if Fig. 2 draws the paper's three grain sizes", INTEGER,
          dm.fig2_as_paper),
    Macro("fig2_shows", "how many grain sizes Fig. 2 shows, in words", TEXT, dm.fig2_shows),
    *(Macro(f"{name}_caption", f"the caption of {name} (its module's words, as the report's)",
            TEXT, dm.caption(name)) for name in shared_captions()),
    Macro("n_fakir_planes", "number of fakir planes (D, Delta)", INTEGER, dm.n_fakir_planes),
    Macro("fakir_planes_word", "the same in words", TEXT, dm.fakir_planes_word),
    Macro("design_in_words", "the grain sizes and fakir planes, in words", TEXT,
          dm.design_in_words),
    Macro("spacings_mm", "their spacings, widest first, mm", TEXT, dm.spacings_mm),
    Macro("per_spacing_slopes", "the slopes against d_g of every spacing, in words", TEXT,
          dm.per_spacing_slopes),
]  # fmt: skip

# The counts the text writes with their noun ("Of 14 curves", "1 plane"; words.plural): each
# count's macro has a twin ``<key>_with_noun``.
_NOUNS = {"n_datasets": "dataset", "n_runs": "run", "n_points": "point", "n_hc_cases":
          "combination", "n_model_comparisons": "curve", "n_series_curves": "curve",
          "n_validated": "published value", "n_validated_own": "number",
          "collapse_n_planes": "plane",
          "estimators_n_designs": "design"}  # fmt: skip


def _with_noun(count: Macro, noun: str) -> Macro:
    def compute(r: Results) -> str | None:
        n = count.compute(r)
        return None if n is None else plural(int(n), noun, in_words=False)

    return Macro(f"{count.key}_with_noun", f"{count.description}, with its noun", TEXT, compute)


_COUNTS = {m.key: m for m in _ENTRIES}
# Every macro of the manuscript, by key.
MACROS: dict[str, Macro] = registry(
    [*_ENTRIES, *(_with_noun(_COUNTS[key], noun) for key, noun in _NOUNS.items())]
)


# --------------------------------------------------------------------------------------------
# Values and the macros file
# --------------------------------------------------------------------------------------------


def manuscript_values(
    *,
    fits: pd.DataFrame,
    collapse: Mapping,
    critical: pd.DataFrame,
    validation: pd.DataFrame,
    model_comparison: pd.DataFrame,
    two_stage: Mapping,
    datasets: pd.DataFrame,
    published: Mapping,
    forest_results: Mapping[str, Mapping],
    settings: Mapping,
    study: Mapping,
    macros: Mapping[str, Macro] = MACROS,
) -> dict[str, Any]:
    """The value of every macro, by key, computed from the results (see :class:`Results`)."""
    results = Results(
        fits=fits,
        collapse=collapse,
        critical=critical,
        validation=validation,
        model_comparison=model_comparison,
        two_stage=two_stage,
        datasets=datasets,
        published=published,
        forest_results=forest_results,
        settings=settings,
        study=study,
    )
    return {key: macro.compute(results) for key, macro in macros.items()}


def render_macros(values: Mapping[str, Any], macros: Mapping[str, Macro] = MACROS) -> str:
    """macros.tex: one ``\\newcommand`` per registered macro, sorted by TeX name.

    ``values`` must hold exactly the registered keys; each value is written in its macro's format.
    """
    missing = [key for key in macros if key not in values]
    if missing:
        raise ValueError("macros missing for the manuscript: " + ", ".join(sorted(missing)))
    unknown = [key for key in values if key not in macros]
    if unknown:
        raise ValueError("values for unregistered macros: " + ", ".join(sorted(unknown)))
    lines = [
        {
            "name": TexSafe("\\" + macro.name),
            "key": macro.key,
            "value": macro.format.render(values[macro.key]),
        }
        for macro in sorted(macros.values(), key=lambda m: m.name)
    ]
    return render_template("macros.tex.j2", macros=lines)
