"""The virtual bench: reproducible bytes, the raw-format rules, the physics it simulates, the
calibration on the paper's captions, and the bundled raw_data/ it regenerates."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from fakirplane import bench
from fakirplane.cli import main as cli_main
from fakirplane.errors import InputError
from fakirplane.io.logs import Dataset, load_dataset
from fakirplane.science.law import theta_from_h
from fakirplane.science.thickness.weighings import mass_balance, thickness_points

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "config" / "bench" / "paper.yaml"
RAW = REPO / "raw_data"

BOTTOM_075 = {
    "grain_diameter_mm": 0.75,
    "start": {"theta1_deg": 25.4, "theta2_deg": 46.9, "lambda_mm": 0.71},
    "stop": {"theta1_deg": 22.7, "theta2_deg": 46.3, "lambda_mm": 0.79},
}
# A truth unlike the paper's: lambda = 2 d_g, other grains, density, packing, nails and spacing.
OTHER = {
    "grain_diameter_mm": 0.4,
    "grain_density_kg_m3": 2650,
    "packing_fraction": 0.58,
    "packing_fraction_sd": 0.015,
    "start": {"theta1_deg": 22.0, "theta2_deg": 50.0, "lambda_mm": 0.8},
    "stop": {"theta1_deg": 20.0, "theta2_deg": 48.0, "lambda_mm": 0.8},
    "nail_diameter_mm": 3.0,
    "nail_spacing_mm": 12.0,
    "collapse_slope": 8.0,
    "n_runs": 60,
}


def _write(folder: Path, params: dict, seed: int) -> dict[str, bytes]:
    bench.write_dataset(folder, *bench.simulate_dataset(params, seed))
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _truth_table(truth: dict) -> pd.DataFrame:
    return pd.DataFrame(truth["avalanches"]["rows"], columns=truth["avalanches"]["columns"])


# ---------------------------------------------------------------------------------------------
# Reproducibility


def test_same_seed_same_bytes_and_other_seed_other_bytes(tmp_path):
    first = _write(tmp_path / "a", BOTTOM_075, 7)
    second = _write(tmp_path / "b", BOTTOM_075, 7)
    assert set(first) == {"dataset.yaml", "avalanches.csv", "truth.json"}
    assert first == second
    other = _write(tmp_path / "c", BOTTOM_075, 8)
    assert other["avalanches.csv"] != first["avalanches.csv"]


def test_regenerating_raw_data_gives_the_committed_bytes(tmp_path):
    assert cli_main(["bench", str(PAPER), "--out", str(tmp_path)]) == 0
    made = sorted(p.name for p in tmp_path.iterdir())
    committed = sorted(p.name for p in RAW.iterdir() if p.is_dir())
    assert made == committed and len(made) == 21
    for name in made:
        for file in ("dataset.yaml", "avalanches.csv", "truth.json"):
            assert (tmp_path / name / file).read_bytes() == (RAW / name / file).read_bytes(), (
                f"{name}/{file} differs from a fresh regeneration"
            )


def test_dataset_seed_depends_only_on_its_id():
    assert bench.dataset_seed(2012, "dg0.75_bottom") == bench.dataset_seed(2012, "dg0.75_bottom")
    assert bench.dataset_seed(2012, "dg0.75_bottom") != bench.dataset_seed(2012, "dg0.5_bottom")
    assert bench.dataset_seed(2012, "x") != bench.dataset_seed(2013, "x")


# ---------------------------------------------------------------------------------------------
# Format rules


def _check_format(events: pd.DataFrame, metadata: dict, max_angle_deg: float = 45.0) -> None:
    assert list(events.columns) == ["run", "event", "angle_deg", "mass_g"]
    assert set(events["event"]) <= {"pour", "avalanche", "residual"}
    assert (events["mass_g"] >= 0).all()
    res_a, res_m = metadata["angle_resolution_deg"], metadata["balance_resolution_g"]
    assert np.allclose(events["angle_deg"] / res_a, np.round(events["angle_deg"] / res_a))
    assert np.allclose(events["mass_g"] / res_m, np.round(events["mass_g"] / res_m))
    for _, run in events.groupby("run", sort=False):
        kinds = list(run["event"])
        assert kinds[0] == "pour" and kinds.count("pour") == 1
        assert run["angle_deg"].iloc[0] == 0.0 and run["mass_g"].iloc[0] > 0
        assert kinds[-1] == "residual" and kinds.count("residual") == 1
        assert set(kinds[1:-1]) <= {"avalanche"}
        angles = run["angle_deg"].to_numpy()
        assert np.all(np.diff(angles) >= 0), "angles decrease within a run"
        assert angles.max() <= max_angle_deg
        outflow = run.loc[run["event"] == "avalanche", "mass_g"].sum()
        assert outflow <= run["mass_g"].iloc[0]


@pytest.mark.parametrize(
    "params",
    [
        BOTTOM_075,
        {**BOTTOM_075, "law": "exponential", "n_runs": 5},
        {**BOTTOM_075, "nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711, "collapse_slope": 5.5},
        {**OTHER, "n_runs": 6, "angle_resolution_deg": 0.25, "balance_resolution_g": 0.01},
    ],
    ids=["bottom", "exponential", "fakir", "other-resolutions"],
)
def test_events_obey_the_raw_format(params):
    metadata, events, truth = bench.simulate_dataset(params, 3)
    _check_format(events, metadata)
    assert (events["event"] == "avalanche").sum() >= 3 * metadata.get("n_runs", 1)
    assert metadata["synthetic"] is True and metadata["generator"] == "fakirplane.bench"
    assert "synthetic" in metadata["description"].lower()


def test_written_files_round_trip(tmp_path):
    metadata, events, truth = bench.simulate_dataset(BOTTOM_075, 11)
    bench.write_dataset(tmp_path, metadata, events, truth)
    assert yaml.safe_load((tmp_path / "dataset.yaml").read_text()) == metadata
    back = pd.read_csv(tmp_path / "avalanches.csv")
    pd.testing.assert_frame_equal(back, events, check_dtype=False)
    assert json.loads((tmp_path / "truth.json").read_text())["seed"] == 11
    assert b"\r" not in (tmp_path / "avalanches.csv").read_bytes()


def test_bundled_data_pass_the_loader_and_mass_balance():
    for folder in sorted(p for p in RAW.iterdir() if p.is_dir()):
        ds = load_dataset(folder)
        qc = mass_balance(ds)
        assert (qc["status"] == "ok").all(), folder.name


# ---------------------------------------------------------------------------------------------
# Physics


def test_mass_is_conserved_and_the_spill_is_the_stated_fraction():
    params = {**BOTTOM_075, "n_runs": 10}
    _, events, truth = bench.simulate_dataset(params, 5)
    table = _truth_table(truth)
    for run in truth["runs"]:
        rows = table[table["run"] == run["run"]]
        assert math.isclose(
            run["poured_g"], rows["flowed_g"].sum() + run["residual_g"], rel_tol=1e-8
        )
        # Layers only thin, each avalanche starts where the previous one stopped.
        assert np.all(rows["h_after_mm"] < rows["h_before_mm"])
        assert np.allclose(rows["h_before_mm"].iloc[1:], rows["h_after_mm"].iloc[:-1])
        assert math.isclose(rows["h_before_mm"].iloc[0], run["h0_mm"], rel_tol=1e-8)
    fraction = table["spilled_g"] / table["flowed_g"]
    assert fraction.between(0.003 - 1e-9, 0.008 + 1e-9).all()
    assert np.allclose(table["collected_g"], table["flowed_g"] - table["spilled_g"])
    # The recorded masses are the collected ones, rounded to the balance.
    recorded = events.loc[events["event"] == "avalanche", "mass_g"].to_numpy()
    assert np.all(np.abs(recorded - table["collected_g"].to_numpy()) <= 0.05 + 1e-9)


def test_packing_fraction_scatters_run_to_run_around_the_nominal_value():
    params = {**BOTTOM_075, "n_runs": 200, "max_angle_deg": 20.0}  # no avalanche: fast
    metadata, _, truth = bench.simulate_dataset(params, 9)
    phi = np.array([r["packing_fraction"] for r in truth["runs"]])
    assert metadata["packing_fraction"] == 0.6
    assert abs(phi.mean() - 0.6) < 0.003
    assert 0.008 < phi.std() < 0.012


@pytest.mark.parametrize("law", ["hyperbolic", "exponential"])
def test_start_and_stop_points_lie_on_the_true_curves(law):
    params = {**BOTTOM_075, "law": law, "n_runs": 40}
    _, _, truth = bench.simulate_dataset(params, 21)
    table = _truth_table(truth)
    start, stop = truth["curves"]["start"], truth["curves"]["stop"]
    on_start = table["angle_deg"] - theta_from_h(
        table["h_before_mm"], start["theta1_deg"], start["theta2_deg"], start["lambda_mm"], law
    )
    thick = table["h_after_mm"] > 0
    on_stop = table.loc[thick, "angle_deg"] - theta_from_h(
        table.loc[thick, "h_after_mm"],
        stop["theta1_deg"],
        stop["theta2_deg"],
        stop["lambda_mm"],
        law,
    )
    assert len(table) > 200
    assert abs(on_start.mean()) < 0.1 and 0.3 < on_start.std() < 0.5  # trigger sd 0.4
    assert abs(on_stop.mean()) < 0.1 and 0.22 < on_stop.std() < 0.4  # stop sd 0.3
    # Recorded angles are the true ones read to 0.1 degree.
    assert np.all(np.abs(table["angle_recorded_deg"] - table["angle_deg"]) <= 0.05 + 1e-9)
    # Points only where the paper had them.
    d_mm = params["grain_diameter_mm"]
    assert table["h_before_mm"].max() / d_mm < 21 and table["angle_deg"].max() <= 45


def test_exponential_law_is_the_one_written():
    params = {**BOTTOM_075, "law": "exponential", "n_runs": 40}
    _, events_exp, truth = bench.simulate_dataset(params, 4)
    _, events_hyp, _ = bench.simulate_dataset(BOTTOM_075, 4)
    assert truth["law"] == "exponential"
    assert not events_exp.equals(events_hyp)
    table = _truth_table(truth)
    start = truth["curves"]["start"]
    args = (table["h_before_mm"], start["theta1_deg"], start["theta2_deg"], start["lambda_mm"])
    rms_exp = np.sqrt(np.mean((table["angle_deg"] - theta_from_h(*args, "exponential")) ** 2))
    rms_hyp = np.sqrt(np.mean((table["angle_deg"] - theta_from_h(*args, "hyperbolic")) ** 2))
    assert rms_exp < 0.5 < 2 * rms_exp < rms_hyp


def test_fakir_plane_raises_theta1_only():
    fakir = {**BOTTOM_075, "nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711}
    _, _, by_value = bench.simulate_dataset(
        {**fakir, "delta_tan_theta1": {"start": 0.1284, "stop": 0.1544}}, 1
    )
    assert by_value["curves"]["start"]["theta1_deg"] == pytest.approx(31.1, abs=0.01)
    assert by_value["curves"]["stop"]["theta1_deg"] == pytest.approx(29.8, abs=0.01)
    for curve in ("start", "stop"):
        assert by_value["curves"][curve]["theta2_deg"] == BOTTOM_075[curve]["theta2_deg"]
        assert by_value["curves"][curve]["lambda_mm"] == BOTTOM_075[curve]["lambda_mm"]
    _, _, by_slope = bench.simulate_dataset({**fakir, "collapse_slope": 5.5}, 1)
    expected = 5.5 * 2.0 * 0.75 / 7.0711**2
    assert by_slope["curves"]["stop"]["delta_tan_theta1"] == pytest.approx(expected)


def test_thickness_inference_recovers_the_true_h_on_a_non_paper_truth():
    for law, seed in (("hyperbolic", 31), ("exponential", 32)):
        metadata, events, truth = bench.simulate_dataset({**OTHER, "law": law}, seed)
        dataset = Dataset(id="other", folder=Path("."), metadata=metadata, events=events, sha256={})
        points = thickness_points(dataset)
        true = bench.truth_points(truth)
        merged = points.merge(true, on=["run", "avalanche", "curve"], suffixes=("", "_true"))
        assert len(merged) == len(points) == len(true) > 300
        assert np.allclose(merged["angle_deg"], merged["angle_recorded_deg"])
        z = (merged["h_mm"] - merged["h_mm_true"]) / merged["h_sd_mm"]
        assert np.mean(np.abs(z) <= 2) >= 0.9, f"{law}: {np.mean(np.abs(z) <= 2):.3f}"
        assert abs(z.mean()) < 0.5  # no bias beyond half a stated sd


# ---------------------------------------------------------------------------------------------
# Calibration on the paper


def _paper_truth() -> pd.DataFrame:
    rows = []
    for did, params, _ in bench.load_config(PAPER):
        p = bench.resolve_params(params)
        for curve, c in p["curves"].items():
            rows.append(
                {
                    "id": did,
                    "d": p["grain_diameter_mm"],
                    "D": p["nail_diameter_mm"],
                    "S": p["nail_spacing_mm"],
                    "curve": curve,
                    **c,
                }
            )
    return pd.DataFrame(rows)


def test_paper_calibration_holds_the_caption_values_and_trends():
    t = _paper_truth()
    assert len(t) == 2 * 21 and t["id"].nunique() == 21
    sizes = sorted(t["d"].unique())
    assert len(sizes) >= 7 and sizes[0] == 0.13 and sizes[-1] == 1.2
    assert {0.33, 0.75, 1.2} <= set(sizes)
    bottom = t[t["S"].isna()].set_index(["d", "curve"])
    fig2 = {
        (0.33, "start"): (27.6, 59.1, 0.31),
        (0.75, "start"): (25.4, 46.9, 0.71),
        (1.2, "start"): (19.1, 36.4, 1.1),
        (0.33, "stop"): (23.1, 58.8, 0.31),
        (0.75, "stop"): (22.7, 46.3, 0.79),
        (1.2, "stop"): (17.3, 35.5, 1.1),
    }
    for key, values in fig2.items():
        row = bottom.loc[key]
        assert (row["theta1_deg"], row["theta2_deg"], row["lambda_mm"]) == values
    for curve in ("start", "stop"):
        b = bottom.xs(curve, level="curve").sort_index()
        tan1, tan2 = np.tan(np.radians(b["theta1_deg"])), np.tan(np.radians(b["theta2_deg"]))
        assert tan1.between(0.3, 0.53).all()
        assert np.all(np.diff(tan2) < 0) and tan2.iloc[0] > 1.8 and tan2.iloc[-1] < 0.75
        assert (b["lambda_mm"] / b.index).between(0.8, 1.25).all()
    gap = (
        bottom.xs("start", level="curve")["theta1_deg"]
        - bottom.xs("stop", level="curve")["theta1_deg"]
    )
    assert gap.between(1.5, 4.6).all() and 1.8 < gap.mean() < 3.0
    # Fig. 4 caption: theta1 at 0.75 mm on both fakir planes.
    fakir = t[(t["d"] == 0.75) & t["S"].notna()].set_index(["S", "curve"])["theta1_deg"]
    expected = {(14.1421, "start"): 26.7, (7.0711, "start"): 31.1}
    expected |= {(14.1421, "stop"): 24.8, (7.0711, "stop"): 29.8}
    for key, value in expected.items():
        assert fakir.loc[key] == pytest.approx(value, abs=0.01)


def test_paper_calibration_gives_the_fig5_and_fig6_slopes():
    t = _paper_truth()
    f = t[t["S"].notna()]
    y = f["delta_tan_theta1"]
    for spacing, slope in ((14.1421, 0.07), (7.0711, 0.22)):
        s = f[f["S"] == spacing]
        fitted = (s["d"] * s["delta_tan_theta1"]).sum() / (s["d"] ** 2).sum()
        assert fitted == pytest.approx(slope, abs=5e-4)
        # Modest scatter about the line, none of it systematic between start and stop.
        ratio = s["delta_tan_theta1"] / (slope * s["d"])
        assert ratio.between(0.5, 1.4).all() and ratio.std() > 0.05
    x = f["D"] * f["d"] / f["S"] ** 2
    assert 5.4 < (x * y).sum() / (x**2).sum() < 5.7


def test_bundled_points_stay_in_the_papers_range():
    for folder in sorted(p for p in RAW.iterdir() if p.is_dir()):
        truth = json.loads((folder / "truth.json").read_text())
        d_mm = truth["parameters"]["grain_diameter_mm"]
        table = _truth_table(truth)
        assert table["angle_deg"].max() <= 45.0
        assert table["h_before_mm"].max() / d_mm <= 21.0
        assert len(table) >= 30, f"{folder.name}: only {len(table)} avalanches"


# ---------------------------------------------------------------------------------------------
# Bad parameters


def test_bad_parameters_are_all_reported_at_once():
    bad = {
        **BOTTOM_075,
        "matrial": "sand",
        "nail_diameter_mm": 3.0,
        "nail_spacing_mm": 2.0,
        "packing_fraction": 0.9,
        "stop": {"theta1_deg": 30.0, "theta2_deg": 20.0, "lambda_mm": 0.5},
    }
    with pytest.raises(InputError) as error:
        bench.simulate_dataset(bad, 1)
    text = str(error.value)
    assert len(error.value.problems) >= 5
    for fragment in (
        "matrial",
        "did you mean 'material'",
        "nail_spacing_mm",
        "packing_fraction",
        "theta2",
    ):
        assert fragment in text


def test_cli_reports_a_bad_file_without_traceback(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("seed: 1\ngrain: []\n")
    assert cli_main(["bench", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "unknown key 'grain'" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# Options of the designs the estimators are scored on


def test_heavy_tailed_triggers_keep_the_sd_with_fatter_tails():
    """Student-t triggers (3 dof) scaled to the same sd: the start points' residuals about the
    true curve have the sd of normal ones and a much larger kurtosis."""
    residuals = {}
    for noise in ("normal", "student_t"):
        params = {**BOTTOM_075, "n_runs": 400, "trigger_noise": noise, "trigger_dof": 3.0}
        _, _, truth = bench.simulate_dataset(params, 4)
        av = _truth_table(truth)
        first = av[av["avalanche"] == 1]  # never clamped by an earlier avalanche
        c = truth["curves"]["start"]
        model = theta_from_h(
            first["h_before_mm"].to_numpy(), c["theta1_deg"], c["theta2_deg"], c["lambda_mm"]
        )
        residuals[noise] = first["angle_deg"].to_numpy() - model
    normal, heavy = residuals["normal"], residuals["student_t"]
    assert np.std(heavy) == pytest.approx(np.std(normal), rel=0.15)

    def kurtosis(r):
        return float(np.mean((r - r.mean()) ** 4) / np.var(r) ** 2 - 3.0)

    assert abs(kurtosis(normal)) < 0.6 < kurtosis(heavy)


def test_logs_can_leave_out_the_packing_sd_and_the_tilt_limit():
    meta, _, truth = bench.simulate_dataset(
        {**BOTTOM_075, "state_packing_fraction_sd": False, "declare_max_tilt": False}, 3
    )
    assert "packing_fraction_sd" not in meta and "max_tilt_deg" not in meta
    # The truth records the options set away from their defaults, and only those.
    assert truth["parameters"]["state_packing_fraction_sd"] is False
    assert "trigger_noise" not in truth["parameters"]


def test_a_conditioned_release_never_tilts_on_and_keeps_the_default_draws():
    """The default draws are those of the bundled logs; 'conditioned' draws each stop given the
    release, so no avalanche needs a further tilt."""
    same = bench.simulate_dataset({**BOTTOM_075, "release": "tilt_on"}, 8)
    assert same[1].equals(bench.simulate_dataset(BOTTOM_075, 8)[1])
    _, events, truth = bench.simulate_dataset({**BOTTOM_075, "release": "conditioned"}, 8)
    av = _truth_table(truth)
    assert (av["h_after_mm"] < av["h_before_mm"]).all()
    assert truth["parameters"]["release"] == "conditioned"
    with pytest.raises(InputError, match="unknown release"):
        bench.resolve_params({**BOTTOM_075, "release": "sometimes"})


def test_scatter_offsets_are_independent_shared_or_correlated():
    rng = np.random.default_rng(0)
    draws = {
        s: np.array(
            [list(bench.params.scatter_offsets(rng, 0.01, s, 0.5).values()) for _ in range(4000)]
        )
        for s in ("independent", "shared", "correlated")
    }
    for structure, rho in (("independent", 0.0), ("shared", 1.0), ("correlated", 0.5)):
        d = draws[structure]
        assert d.std(axis=0) == pytest.approx([0.01, 0.01], rel=0.05)
        assert np.corrcoef(d.T)[0, 1] == pytest.approx(rho, abs=0.05)


def test_a_parameter_file_scatters_its_planes_about_the_collapse_line():
    config = yaml.safe_load(PAPER.read_text())
    for grain in config["grains"]:
        grain.pop("fakir")
    for geometry in config["planes"].values():
        if geometry.get("nail_spacing_mm"):
            geometry["collapse_slope"] = 5.5
    config["scatter"] = {"tau": 0.01, "structure": "shared"}
    expanded = bench.expand_config(config)
    fakir = [p for _, p, _ in expanded if p.get("nail_spacing_mm")]
    assert fakir and all("collapse_slope" not in p for p in fakir)
    for p in fakir:
        x = p["nail_diameter_mm"] * p["grain_diameter_mm"] / p["nail_spacing_mm"] ** 2
        u = {c: p["delta_tan_theta1"][c] - 5.5 * x for c in ("start", "stop")}
        assert u["start"] == pytest.approx(u["stop"])  # shared by the two curves
    offsets = [p["delta_tan_theta1"]["start"] for p in fakir]
    assert len(set(offsets)) == len(offsets)  # one draw per plane
    config["scatter"] = {"tau": -1, "structure": "sideways"}
    with pytest.raises(InputError) as caught:
        bench.expand_config(config)
    assert "tau" in caught.value.render() and "sideways" in caught.value.render()
