"""Forest design calculator: eqs. (3)-(6) against numbers worked out here with plain math.

The physics is ``science.forest.calculator``, its text and JSON ``report.forest_text``, its figure
``report.forest_figure`` and its command line ``python -m fakirplane forest`` (``cli.forest``).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pandas as pd
import pytest

from fakirplane.errors import InputError
from fakirplane.report import forest_figure, forest_text
from fakirplane.science.collapse import critical
from fakirplane.science.forest import calculator as forest

Z = 1.959963984540054


def tan_deg(a):
    return math.tan(math.radians(a))


def atan_deg(t):
    return math.degrees(math.atan(t))


# Fig. 2 caption, d_g = 0.75 mm (start: 25.4, 46.9, 0.71; stop: 22.7, 46.3, 0.79).
BEADS = {
    "source": "test beads",
    "grain_diameter_mm": 0.75,
    "start": {"theta1_deg": 25.4, "theta2_deg": 46.9, "lambda_mm": 0.71},
    "stop": {"theta1_deg": 22.7, "theta2_deg": 46.3, "lambda_mm": 0.79},
}
# Fig. 2 caption, d_g = 1.2 mm: the smallest theta2 - theta1, easiest to overturn.
COARSE = {
    "source": "test coarse beads",
    "grain_diameter_mm": 1.2,
    "start": {"theta1_deg": 19.1, "theta2_deg": 36.4, "lambda_mm": 1.1},
    "stop": {"theta1_deg": 17.3, "theta2_deg": 35.5, "lambda_mm": 1.1},
}
COLLAPSE = {"slope": 5.5, "slope_ci95": [5.0, 6.0]}


def run(scenario, bottom=BEADS, collapse=COLLAPSE):
    return forest.scenario_result(scenario, bottom, collapse)


# ---------------------------------------------------------------- eq. (3), (5), (6) by hand


def test_paper_dense_plane_matches_hand_computed_eqs_3_5_6():
    # The paper's denser plane: D = 2 mm, Delta = 5 sqrt(2) mm, d_g = 0.75 mm.
    spacing = 5 * math.sqrt(2)
    res = run({"obstacle_diameter_mm": 2.0, "spacing_mm": spacing})
    x = 2.0 * 0.75 / 50.0  # D d_g / Delta^2, Delta^2 = 50 mm^2
    assert res["forest"]["x_D_dg_density"] == pytest.approx(0.03, rel=1e-12)
    assert res["forest"]["x_D_dg_density"] == pytest.approx(x, rel=1e-12)

    start = res["curves"]["start"]
    t1 = atan_deg(math.tan(math.radians(25.4)) + 5.5 * 0.03)  # = 32.61 deg
    assert start["theta1_forest_deg"] == pytest.approx(t1, abs=1e-9)
    assert start["theta1_forest_deg"] == pytest.approx(32.61, abs=0.01)
    assert start["delta_theta1_deg"] == pytest.approx(t1 - 25.4, abs=1e-9)
    lo = atan_deg(tan_deg(25.4) + 5.0 * 0.03) - 25.4
    hi = atan_deg(tan_deg(25.4) + 6.0 * 0.03) - 25.4
    assert start["delta_theta1_ci95_deg"] == pytest.approx([lo, hi], abs=1e-9)
    assert start["delta_tan_theta1"] == pytest.approx(0.165, rel=1e-12)

    # Eqs. (5) and (6) use the bottom term of eq. (4): tan theta2 - tan theta1(forest).
    span = tan_deg(46.9) - (tan_deg(25.4) + 0.165)  # 1.06862 - 0.63983 = 0.42879
    assert span == pytest.approx(0.42879, abs=1e-5)
    # eq. (6): h_c / d_g = span / alpha * Delta^2 / (D d_g) = 0.42879 / 5 * 50 / 1.5 = 2.8586
    assert start["h_c_eq6_over_d"] == pytest.approx(span / 5 * 50 / 1.5, rel=1e-12)
    assert start["h_c_eq6_over_d"] == pytest.approx(2.8586, abs=1e-4)
    assert start["h_c_eq6_mm"] == pytest.approx(0.75 * span / 5 * 50 / 1.5, rel=1e-12)
    a_lo, a_hi = 5 * math.exp(-Z * 0.2), 5 * math.exp(Z * 0.2)  # alpha = 5 +- 1, log-normal
    assert start["h_c_eq6_ci95_mm"] == pytest.approx(
        [0.75 * span / a_hi * 50 / 1.5, 0.75 * span / a_lo * 50 / 1.5], rel=1e-12
    )
    # eq. (5): h_c = lambda (span / (slope x) - 1) = 0.71 (0.42879 / 0.165 - 1) = 1.1351 mm
    assert start["h_c_eq5_mm"] == pytest.approx(0.71 * (span / 0.165 - 1), rel=1e-12)
    assert start["h_c_eq5_mm"] == pytest.approx(1.1351, abs=1e-4)
    # A larger slope means an earlier crossover: the CI is ordered [slope_hi, slope_lo], and
    # the slope moves theta1(forest) too.
    span_hi = tan_deg(46.9) - (tan_deg(25.4) + 6.0 * 0.03)
    span_lo = tan_deg(46.9) - (tan_deg(25.4) + 5.0 * 0.03)
    assert start["h_c_eq5_ci95_mm"] == pytest.approx(
        [0.71 * (span_hi / 0.18 - 1), 0.71 * (span_lo / 0.15 - 1)], rel=1e-12
    )

    stop = res["curves"]["stop"]
    assert stop["theta1_forest_deg"] == pytest.approx(atan_deg(tan_deg(22.7) + 0.165), abs=1e-9)
    assert not res["extrapolation"]  # D/d_g = 2.67, (Delta - D)/d_g = 6.76: inside
    assert res["forest"]["D_over_d"] == pytest.approx(2 / 0.75)
    assert res["forest"]["gap_over_d"] == pytest.approx((spacing - 2) / 0.75)


def test_critical_thickness_scalars_are_eqs_5_and_6():
    # science.collapse.critical is the one home of h_c: eq. (6) and eq. (5), as used above.
    t1f = atan_deg(tan_deg(25.4) + 0.165)
    span = tan_deg(46.9) - tan_deg(t1f)
    assert critical.critical_thickness_eq6_mm(t1f, 46.9, 5.0, 0.03, 0.75) == pytest.approx(
        0.75 * span / (5.0 * 0.03), rel=1e-12
    )
    exact = critical.crossover_thickness(tan_deg(t1f), tan_deg(46.9), 5.5 * 0.03, 0.71)
    assert exact.crossover
    assert exact.h_c_mm == pytest.approx(0.71 * (span / 0.165 - 1.0), rel=1e-12)


def test_h_s_from_slope_and_alpha():
    res = run({"obstacle_diameter_mm": 2.0, "spacing_mm": 14.14})
    assert res["h_s_over_d"] == pytest.approx(1.1)
    assert res["h_s_mm"] == pytest.approx(0.825)
    sd_slope = 1.0 / (2 * Z)  # CI [5, 6] is +- 1.96 sd
    rel = math.sqrt((sd_slope / 5.5) ** 2 + (1 / 5) ** 2)
    assert res["h_s_ci95_mm"] == pytest.approx(
        [0.825 * math.exp(-Z * rel), 0.825 * math.exp(Z * rel)], rel=1e-12
    )
    # The pipeline's own h_s, when given, is used as it is.
    res2 = run(
        {"obstacle_diameter_mm": 2.0, "spacing_mm": 14.14},
        collapse={**COLLAPSE, "h_s_over_d": 1.2, "h_s_over_d_ci95": [0.9, 1.6]},
    )
    assert res2["h_s_mm"] == pytest.approx(0.9)
    assert res2["h_s_ci95_mm"] == pytest.approx([0.675, 1.2])


def test_h_of_theta_table_and_theta_of_h_match_the_hyperbolic_law():
    res = run(
        {
            "obstacle_diameter_mm": 2.0,
            "spacing_mm": 10.0,
            "angles_deg": [30.0, 50.0, 20.0],
            "thickness_mm": [3.0],
        }
    )
    x = 2 * 0.75 / 100
    t1f = atan_deg(tan_deg(25.4) + 5.5 * x)
    row = next(r for r in res["table"] if r["angle_deg"] == 30.0)
    # Inverse of eq. (1): h = lambda (tan theta2 - tan theta) / (tan theta - tan theta1).
    bare = 0.71 * (tan_deg(46.9) - tan_deg(30)) / (tan_deg(30) - tan_deg(25.4))
    withf = 0.71 * (tan_deg(46.9) - tan_deg(30)) / (tan_deg(30) - math.tan(math.radians(t1f)))
    assert row["start"]["no_forest"]["h_mm"] == pytest.approx(bare, rel=1e-9)
    assert row["start"]["forest"]["h_mm"] == pytest.approx(withf, rel=1e-9)
    assert row["start"]["forest"]["h_mm"] > row["start"]["no_forest"]["h_mm"]
    assert row["start"]["forest"]["holds"] == "up_to"
    assert [r["angle_deg"] for r in res["table"]] == [20.0, 30.0, 50.0]  # sorted
    assert res["table"][0]["start"]["forest"]["holds"] == "any"  # below theta1
    assert res["table"][-1]["stop"]["no_forest"]["holds"] == "none"  # above theta2
    q = res["thickness"][0]
    expected = atan_deg(tan_deg(t1f) + (tan_deg(46.9) - tan_deg(t1f)) / (1 + 3.0 / 0.71))
    assert q["start"]["theta_forest_deg"] == pytest.approx(expected, abs=1e-9)
    assert q["h_over_d"] == pytest.approx(4.0)
    assert not q["beyond_data"]


# ---------------------------------------------------------------- extremes


def test_very_sparse_forest_gives_no_shift():
    res = run({"obstacle_diameter_mm": 2.0, "spacing_mm": 1e5})
    x = 2 * 0.75 / 1e10
    for curve in forest.CURVES:
        c = res["curves"][curve]
        assert c["delta_tan_theta1"] == pytest.approx(5.5 * x, rel=1e-12)
        assert abs(c["delta_theta1_deg"]) < 1e-6
        span = tan_deg(c["theta2_deg"]) - (tan_deg(c["theta1_inf_deg"]) + 5.5 * x)
        assert c["h_c_eq6_over_d"] == pytest.approx(span / 5 / x, rel=1e-12)
        assert not c["theta1_exceeds_theta2"]
    for row in res["table"]:
        for curve in forest.CURVES:
            a, b = row[curve]["no_forest"], row[curve]["forest"]
            assert a["holds"] == b["holds"]
            if a["h_mm"] is not None:
                assert b["h_mm"] == pytest.approx(a["h_mm"], rel=1e-4)
    # Spacing / d_g = 1.3e5: far outside (Delta - D)/d_g <= 100, and said so.
    assert res["extrapolation"]
    assert any("(Delta - D)/d_g" in r for r in res["extrapolation_reasons"])


def test_very_dense_forest_lifts_theta1_above_theta2_and_says_what_it_means():
    # D = 2.4 mm, Delta = 5 mm, d_g = 1.2 mm: x = 2.88 / 25 = 0.1152, slope x = 0.6336.
    res = run({"obstacle_diameter_mm": 2.4, "spacing_mm": 5.0}, bottom=COARSE)
    start = res["curves"]["start"]
    t1f = atan_deg(tan_deg(19.1) + 5.5 * 0.1152)
    assert t1f == pytest.approx(44.42, abs=0.01)
    assert start["theta1_forest_deg"] == pytest.approx(t1f, abs=1e-9)
    assert start["theta1_exceeds_theta2"] is True
    assert "thick layers are more stable than thin ones" in start["message"]
    assert "any thickness" in start["message"]
    # eq. (5): the forest term 0.6336 exceeds the bottom term, negative here, even at h = 0:
    # no crossover, and no number for h_c.
    assert not start["crossover"] and start["crossover_regime"] == critical.FOREST_EVERYWHERE
    assert math.isnan(start["h_c_eq5_mm"]) and all(map(math.isnan, start["h_c_eq5_ci95_mm"]))
    assert start["h_c_eq6_mm"] == 0.0  # the scaling has no meaning here: 0, not negative
    assert res["extrapolation"]
    holds = [r["start"]["forest"]["holds"] for r in res["table"]]
    assert "at_least" in holds and "any" in holds
    for r in res["table"]:
        for curve in forest.CURVES:
            for cell in r[curve].values():
                assert cell["h_mm"] is None or cell["h_mm"] >= 0.0  # never negative
    # Between theta2 and theta1(forest), h(theta) is a minimum thickness and grows with theta.
    minima = [
        r["start"]["forest"]["h_mm"]
        for r in res["table"]
        if r["start"]["forest"]["holds"] == "at_least"
    ]
    assert minima == sorted(minima)
    text = forest_text.format_text(res)
    assert "exceeds theta2" in text and ">= " in text
    assert "start: no crossover: the forest term is at least the bottom term" in " ".join(
        text.split()
    )
    assert "nan" not in text.lower()
    assert "<= -" not in text and ">= -" not in text


# ---------------------------------------------------------------- limits and lattices


def test_rocks_in_a_trunk_forest_are_inside_the_paper_ranges_but_h_c_is_not():
    # 0.2 m trunks, 4 m apart, 5 cm rocks: D/d_g = 4 and (Delta - D)/d_g = 3800/50 = 76.
    res = run({"obstacle_diameter_mm": 200, "spacing_mm": 4000, "grain_diameter_mm": 50})
    assert res["forest"]["D_over_d"] == pytest.approx(4.0)
    assert res["forest"]["gap_over_d"] == pytest.approx(76.0)
    assert all(lim["inside"] for lim in res["limits"])
    # ...but h_c lies beyond the thickest layers measured (below): that is an extrapolation,
    # and the text says so once, not "extrapolation: no" and then a note saying otherwise.
    assert res["extrapolation"] is True
    assert [r.split(":")[0] for r in res["extrapolation_reasons"]] == ["start", "stop"]
    text = forest_text.format_text(res)
    assert "EXTRAPOLATION: yes" in text and "extrapolation: no" not in text
    x = 200 * 50 / 4000**2  # 6.25e-4
    start = res["curves"]["start"]
    assert start["delta_theta1_deg"] == pytest.approx(
        atan_deg(tan_deg(25.4) + 5.5 * x) - 25.4, abs=1e-12
    )
    assert start["delta_theta1_deg"] == pytest.approx(0.1605, abs=1e-4)
    # lambda is scaled from the 0.75 mm beads: 0.71 * 50 / 0.75 = 47.33 mm, and said so.
    assert start["lambda_mm"] == pytest.approx(0.71 * 50 / 0.75)
    assert any("scaled" in n for n in res["notes"])
    # h_c/d_g (eq. 6) = (1.06862 - 0.47827) / 5 / 6.25e-4 = 188.9: far beyond h/d_g = 20.
    span = tan_deg(46.9) - (tan_deg(25.4) + 5.5 * x)
    assert start["h_c_eq6_over_d"] == pytest.approx(span / 5 / x, rel=1e-12)
    assert start["h_c_eq6_over_d"] == pytest.approx(188.9, abs=0.1)
    assert start["h_c_eq5_over_d"] == pytest.approx(0.71 * 50 / 0.75 * (span / (5.5 * x) - 1) / 50)
    assert any("h_c (eq. 5)" in r and "beyond" in r for r in res["extrapolation_reasons"])
    assert not any("h_c (eq. 5)" in n for n in res["notes"])


def test_the_paper_own_design_is_inside_the_paper_ranges():
    """The paper states 1.5 <~ D/d_g <~ 15 and 4 <~ (Delta - D)/d_g <~ 100, rounded: its finest
    beads (0.13 mm) on its 2 mm nails are D/d_g = 15.4, inside; a little beyond is not."""
    for grain in (0.13, 1.2):
        for spacing in (5 * math.sqrt(2), 10 * math.sqrt(2)):
            res = run(
                {"obstacle_diameter_mm": 2.0, "spacing_mm": spacing, "grain_diameter_mm": grain}
            )
            assert all(lim["inside"] for lim in res["limits"]), res["limits"]
    paper = {"obstacle_diameter_mm": 2.0, "spacing_mm": 7.0711, "grain_diameter_mm": 0.13}
    d_limit = run(paper)["limits"][0]
    assert d_limit["message"] == "D/d_g = 15.4 is inside the paper's range 1.5-15.4"
    finer = run({"obstacle_diameter_mm": 2.0, "spacing_mm": 7.0711, "grain_diameter_mm": 0.125})
    assert "D/d_g = 16.0 is OUTSIDE" in " ".join(finer["extrapolation_reasons"])


def test_snow_grains_with_trunks_are_an_extrapolation():
    # 1 mm snow grains, 0.3 m trunks 5 m apart: D/d_g = 300, far above 15.
    res = run({"obstacle_diameter_mm": 300, "spacing_mm": 5000, "grain_diameter_mm": 1.0})
    assert res["forest"]["D_over_d"] == pytest.approx(300.0)
    assert res["extrapolation"] is True
    d_limit = next(lim for lim in res["limits"] if lim["quantity"] == "D_over_d")
    assert not d_limit["inside"] and "OUTSIDE" in d_limit["message"]
    assert any("D/d_g = 300" in r for r in res["extrapolation_reasons"])
    assert "EXTRAPOLATION: yes" in forest_text.format_text(res)


def test_thick_requested_layer_is_flagged():
    res = run({"obstacle_diameter_mm": 2, "spacing_mm": 10, "thickness_mm": [7.5, 30.0]})
    rows = {r["h_mm"]: r for r in res["thickness"]}
    assert not rows[7.5]["beyond_data"]  # h/d_g = 10
    assert rows[30.0]["beyond_data"]  # h/d_g = 40 > 20
    assert res["extrapolation"]
    assert any("h/d_g = 40" in r for r in res["extrapolation_reasons"])


def test_triangular_lattice_has_the_larger_density_and_is_flagged():
    sq = run({"obstacle_diameter_mm": 2, "spacing_mm": 10})
    tri = run({"obstacle_diameter_mm": 2, "spacing_mm": 10, "lattice": "triangular"})
    x_tri = 2 * 0.75 * 2 / (math.sqrt(3) * 100)
    assert tri["forest"]["x_D_dg_density"] == pytest.approx(x_tri, rel=1e-12)
    assert tri["forest"]["obstacles_per_m2"] == pytest.approx(2e6 / (math.sqrt(3) * 100))
    assert tri["curves"]["start"]["delta_tan_theta1"] == pytest.approx(
        sq["curves"]["start"]["delta_tan_theta1"] * 2 / math.sqrt(3)
    )
    assert not sq["extrapolation"] and tri["extrapolation"]
    assert any("beyond the paper" in r for r in tri["extrapolation_reasons"])


def test_theta1_ci_with_bottom_uncertainty_adds_in_quadrature():
    bottom = {**BEADS, "start": {**BEADS["start"], "theta1_lo_deg": 25.0, "theta1_hi_deg": 25.9}}
    res = run({"obstacle_diameter_mm": 2, "spacing_mm": 14.14}, bottom=bottom)
    c = res["curves"]["start"]
    lo, hi = c["theta1_forest_ci95_deg"]
    t = c["theta1_forest_deg"]
    assert c["theta1_forest_ci95_with_bottom_deg"] == pytest.approx(
        [t - math.hypot(0.4, t - lo), t + math.hypot(0.5, hi - t)]
    )
    assert "theta1_forest_ci95_with_bottom_deg" not in res["curves"]["stop"]


# ---------------------------------------------------------------- bad input


def test_all_input_problems_reported_at_once():
    with pytest.raises(InputError) as err:
        run(
            {
                "obstacle_diameter_mm": -2,
                "spacing_mm": 0,
                "grain_diameter_mm": "abc",
                "lattice": "hexagonal",
            },
            collapse={"slope": 5.5, "slope_ci95": [6, 7]},
        )
    text = str(err.value)
    assert len(err.value.problems) == 5
    for words in (
        "obstacle diameter must be positive",
        "spacing must be positive",
        "not a finite number",
        "unknown lattice",
        "not inside its CI",
    ):
        assert words in text


@pytest.mark.parametrize(
    ("scenario", "words"),
    [
        ({"obstacle_diameter_mm": 2, "spacing_mm": 2}, "not larger than the obstacle diameter"),
        # A 200 mm trunk with a spacing of 0.004 mm: metres typed as millimetres.
        ({"obstacle_diameter_mm": 200, "spacing_mm": 0.004}, "0.004 m = 4 mm"),
        (
            {"obstacle_diameter_mm": 200, "spacing_mm": 4, "grain_diameter_mm": 50},
            "If the spacing was in metres, 4 m = 4000 mm",
        ),
        # 50 mm "grains" between 2 mm nails 7 mm apart: they cannot pass the 5 mm gap.
        ({"obstacle_diameter_mm": 2, "spacing_mm": 7, "grain_diameter_mm": 50}, "do not fit"),
        ({"obstacle_diameter_mm": 2, "spacing_mm": 7, "grain_diameter_mm": 0.0005}, "metres"),
        ({"obstacle_diameter_mm": 2, "spacing_mm": 7, "grain_diameter_mm": 1e4}, "unit"),
        ({"obstacle_diameter_mm": 2, "spacing_mm": 7, "angles_deg": [95]}, "angles_deg"),
        ({"obstacle_diameter_mm": 2, "spacing_mm": 7, "thickness_mm": [-1]}, "thickness_mm"),
    ],
)
def test_bad_sizes_and_units(scenario, words):
    with pytest.raises(InputError) as err:
        run(scenario)
    assert words in str(err.value)


def test_bad_bottom_parameters():
    bottom = {
        "start": {"theta1_deg": 40, "theta2_deg": 30, "lambda_mm": 1},
        "stop": {"theta1_deg": 20, "theta2_deg": 30, "lambda_mm": -1},
    }
    with pytest.raises(InputError) as err:
        run({"obstacle_diameter_mm": 2, "spacing_mm": 7, "grain_diameter_mm": 1}, bottom=bottom)
    assert len(err.value.problems) == 2
    assert "swapped" in str(err.value) and "lambda_mm must be > 0" in str(err.value)


def fits_table():
    cols = dict(grain_diameter_mm=0.75, theta1_lo_deg=25.0, theta1_hi_deg=25.8, identified=True)
    return pd.DataFrame(
        [
            dict(
                dataset="bare",
                curve="start",
                nail_diameter_mm=None,
                nail_spacing_mm=None,
                theta1_deg=25.4,
                theta2_deg=46.9,
                lambda_mm=0.71,
                **cols,
            ),
            dict(
                dataset="bare",
                curve="stop",
                nail_diameter_mm=None,
                nail_spacing_mm=None,
                theta1_deg=22.7,
                theta2_deg=46.3,
                lambda_mm=0.79,
                **cols,
            ),
            dict(
                dataset="nails7",
                curve="start",
                nail_diameter_mm=2.0,
                nail_spacing_mm=7.07,
                theta1_deg=31.1,
                theta2_deg=46.9,
                lambda_mm=0.71,
                **cols,
            ),
        ]
    )


def test_bottom_from_fits():
    b = forest.bottom_from_fits(fits_table(), "bare")
    assert b["grain_diameter_mm"] == 0.75
    assert b["start"]["theta2_deg"] == 46.9 and b["stop"]["lambda_mm"] == 0.79
    assert b["start"]["theta1_lo_deg"] == 25.0 and b["start"]["identified"] is True
    with pytest.raises(InputError, match="use one of: bare"):
        forest.bottom_from_fits(fits_table(), "nope")
    with pytest.raises(InputError, match="plane with nails"):
        forest.bottom_from_fits(fits_table(), "nails7")
    # an empty fits table: the readable refusal, not a KeyError
    with pytest.raises(InputError, match="use one of: none"):
        forest.bottom_from_fits(fits_table().iloc[:0], "bare")
    # the table's is_fakir column is the plane's kind: a row it marks fakir is refused as such
    marked = fits_table().assign(is_fakir=lambda t: t["dataset"] != "bare")
    marked.loc[marked["dataset"] == "bare", "is_fakir"] = True
    with pytest.raises(InputError, match="'bare' is a plane with nails; the calculator"):
        forest.bottom_from_fits(marked, "bare")


def test_reference_dataset_picks_the_bare_plane_at_that_grain_size():
    fits = fits_table()
    assert forest.reference_dataset(fits, 0.75) == "bare"
    with pytest.raises(InputError, match="among: 0.75"):
        forest.reference_dataset(fits, 1.2)


def test_reference_dataset_matches_grain_sizes_by_the_domain_rule():
    # domain.same_grain: equal to a relative 1e-6, so a rounded-off 0.75 is still 0.75.
    fits = fits_table()
    assert forest.reference_dataset(fits, 0.75 * (1 + 5e-7)) == "bare"
    with pytest.raises(InputError, match="no plane without nails"):
        forest.reference_dataset(fits, 0.75 * (1 + 5e-6))


# ---------------------------------------------------------------- output


def test_json_is_stable_and_strict():
    res = run({"obstacle_diameter_mm": 2.4, "spacing_mm": 5.0}, bottom=COARSE)
    text = forest_text.result_to_json(res)
    assert text == forest_text.result_to_json(
        run({"obstacle_diameter_mm": 2.4, "spacing_mm": 5.0}, bottom=COARSE)
    )
    data = json.loads(text)  # allow_nan=False in the writer: no NaN or Infinity tokens
    assert data["curves"]["start"]["theta1_exceeds_theta2"] is True
    assert data["curves"]["start"]["theta1_forest_deg"] == pytest.approx(
        44.4178, abs=1e-4
    )  # atan(tan 19.1 + 0.6336)


def test_figure_is_one_column_wide_with_both_curves():
    from matplotlib.figure import Figure

    res = run({"obstacle_diameter_mm": 2, "spacing_mm": 7.07})
    fig = forest_figure.forest_figure(res)
    assert isinstance(fig, Figure)
    assert fig.get_size_inches()[0] * 2.54 == pytest.approx(8.6)
    axes = fig.get_axes()
    assert [ax.get_title(loc="left") for ax in axes] == ["(a) start", "(b) stop"]
    for ax, curve in zip(axes, forest.CURVES, strict=True):
        bare, withf = ax.get_lines()[:2]
        # At the thickest plotted layer the curves sit near their own theta1.
        assert bare.get_xdata()[-1] == pytest.approx(
            res["curves"][curve]["theta1_inf_deg"], abs=0.5
        )
        assert withf.get_xdata()[-1] == pytest.approx(
            res["curves"][curve]["theta1_forest_deg"], abs=0.5
        )


def test_fig8_is_the_forest_figure_and_the_numbers_it_draws():
    res = run({"obstacle_diameter_mm": 2, "spacing_mm": 7.07})
    fig, data = forest_figure.fig8(res)
    assert [ax.get_title(loc="left") for ax in fig.get_axes()] == ["(a) start", "(b) stop"]
    assert list(data.columns) == [
        "curve",
        "h_over_d",
        "theta_without_forest_deg",
        "theta_with_forest_deg",
    ]
    pd.testing.assert_frame_equal(data, forest_figure.figure_data(res))
    for ax, curve in zip(fig.get_axes(), forest.CURVES, strict=True):
        drawn = data[data["curve"] == curve]
        assert list(ax.get_lines()[1].get_xdata()) == list(drawn["theta_with_forest_deg"])


# ---------------------------------------------------------------- command line

# The six bare-bottom parameters of the 0.75 mm beads and the collapse slope, as options.
DIRECT = (
    "--theta1-start-deg 25.4 --theta2-start-deg 46.9 --lambda-start-mm 0.71 "
    "--theta1-stop-deg 22.7 --theta2-stop-deg 46.3 --lambda-stop-mm 0.79 "
    "--collapse-slope 5.5 --collapse-slope-ci 5.0 6.0"
).split()


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "fakirplane", "forest", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def test_cli_help():
    out = cli("--help")
    assert out.returncode == 0
    for option in (
        "--obstacle-diameter-mm",
        "--spacing-mm",
        "--grain-diameter-mm",
        "--lattice",
        "--dataset",
        "--collapse-slope-ci",
        "--json",
        "--figure",
    ):
        assert option in out.stdout


def test_cli_json_matches_hand_value_and_figure_is_reproducible(tmp_path):
    args = [*"--obstacle-diameter-mm 2 --spacing-mm 7.0710678 --grain-diameter-mm 0.75".split()]
    args += [*DIRECT, "--json"]
    out = cli(*args, "--figure", str(tmp_path / "a.pdf"))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["curves"]["start"]["theta1_forest_deg"] == pytest.approx(
        atan_deg(tan_deg(25.4) + 5.5 * 0.03), abs=1e-4
    )
    assert data["extrapolation"] is False
    again = cli(*args, "--figure", str(tmp_path / "b.pdf"))
    assert again.stdout == out.stdout
    assert (tmp_path / "a.pdf").read_bytes() == (tmp_path / "b.pdf").read_bytes()
    assert (tmp_path / "a.pdf").read_bytes()[:4] == b"%PDF"


def test_cli_reads_fits_and_collapse_files(tmp_path):
    fits_table().to_csv(tmp_path / "fits.csv", index=False)
    (tmp_path / "collapse.json").write_text(json.dumps(COLLAPSE))
    out = cli(
        "--obstacle-diameter-mm",
        "200",
        "--spacing-mm",
        "4000",
        "--grain-diameter-mm",
        "50",
        "--fits",
        str(tmp_path / "fits.csv"),
        "--dataset",
        "bare",
        "--collapse",
        str(tmp_path / "collapse.json"),
    )
    assert out.returncode == 0, out.stderr
    # the ratios are inside the paper's ranges; h_c (160-190 d_g) is not, and said once
    assert "EXTRAPOLATION: yes" in out.stdout and "extrapolation: no" not in out.stdout
    assert "h_c (eq. 5)" in out.stdout
    assert "dataset bare" in out.stdout
    assert "lambda is scaled" in out.stdout


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (
            "--obstacle-diameter-mm 0 --spacing-mm 7 --grain-diameter-mm 0.75".split() + DIRECT,
            "must be positive",
        ),
        (
            "--obstacle-diameter-mm 200 --spacing-mm 0.004 --grain-diameter-mm 50".split() + DIRECT,
            "--spacing-mm",
        ),
        (
            ["--obstacle-diameter-mm", "2", "--spacing-mm", "7", "--grain-diameter-mm", "0.75"],
            "bare-bottom parameters are missing",
        ),
        (
            "--obstacle-diameter-mm 2 --spacing-mm 7 --dataset x --fits no/such/fits.csv".split(),
            "file not found",
        ),
        (
            ["--obstacle-diameter-mm", "2", "--spacing-mm", "7", "--lattice", "hexagonal"],
            "invalid choice",
        ),
    ],
)
def test_cli_bad_input_exits_2_without_traceback(args, words):
    out = cli(*args)
    assert out.returncode == 2
    assert words in out.stderr
    assert "Traceback" not in out.stderr
    assert out.stdout == ""


def test_cli_in_process_rejects_an_unknown_figure_type(tmp_path, capsys):
    from fakirplane.cli import main

    args = ["forest", "--obstacle-diameter-mm", "2", "--spacing-mm", "7", *DIRECT]
    args += ["--grain-diameter-mm", "0.75"]
    assert main([*args, "--figure", str(tmp_path / "f.jpg")]) == 2
    out = capsys.readouterr()
    assert "unsupported figure type '.jpg'" in out.err and out.out == ""
    assert not (tmp_path / "f.jpg").exists()
    assert main([*args, "--figure", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert "theta1 with forest (deg)" in capsys.readouterr().out


def test_dispatcher_rejects_unknown_command():
    out = subprocess.run(
        [sys.executable, "-m", "fakirplane", "frost"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2
    # argparse names the bad command and lists the known ones (fakirplane.cli).
    assert "invalid choice: 'frost'" in out.stderr and "forest" in out.stderr
    assert "Traceback" not in out.stderr


def test_a_slope_of_fewer_than_three_planes_is_quoted_with_its_unknown_scatter():
    scenario = {"obstacle_diameter_mm": 200, "spacing_mm": 4000, "grain_diameter_mm": 50}
    few = {**COLLAPSE, "n_planes": 1, "scatter_estimated": False, "tau": 0.0}
    result = run(scenario, collapse=few)
    caveat = result["inputs"]["collapse_scatter_caveat"]
    assert "unknown (1 plane, fewer than 3)" in caveat and "assumes tau = 0" in caveat
    text = forest_text.format_text(result)
    slope_line = text.index("Collapse slope")
    assert text.index("the scatter of the planes about the collapse line") > slope_line
    # Enough planes, or a slope given by hand: no caveat.
    for collapse in ({**COLLAPSE, "n_planes": 14, "scatter_estimated": True}, COLLAPSE):
        result = run(scenario, collapse=collapse)
        assert "collapse_scatter_caveat" not in result["inputs"]
        assert "scatter of the planes" not in forest_text.format_text(result)
