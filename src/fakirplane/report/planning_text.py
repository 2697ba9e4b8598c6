"""The planner's result in words and as JSON: what ``python -m fakirplane plan`` prints.

``format_text`` is the report a person reads; ``result_to_json`` the same result as stable JSON
(the format of results/planning/<scenario>.json).
"""

from __future__ import annotations

import math
import textwrap

from ..science.forest.calculator import readable_number
from ..words import plural
from .forest_text import result_to_json

__all__ = ["format_text", "result_to_json"]

SHOWN_ADDITIONS = 10
SHOWN_NOTES = 2  # per addition; the JSON holds them all
QUANTITY_NAMES = {
    "theta1_deg": "theta1",
    "theta2_deg": "theta2",
    "lambda_mm": "lambda",
    "delta_tan_theta1": "Delta tan theta1",
    "h_c_mm": "h_c",
    "collapse_slope": "the collapse slope",
}


def _wrap(text: str, indent: str = "  ", bullet: str = "") -> str:
    return textwrap.fill(
        text, width=96, initial_indent=indent + bullet, subsequent_indent=indent + " " * len(bullet)
    )


def _n(value, digits: int = 3) -> str:
    return "n/a" if value is None else readable_number(value, digits)


def _span(low, high) -> str:
    """A range as 'low-high', or one number when both ends read the same."""
    lo, hi = _n(low), _n(high)
    return lo if lo == hi else f"{lo}-{hi}"


def _plane(row) -> str:
    if row["nail_spacing_mm"] is None:
        return "no nails"
    return f"D = {row['nail_diameter_mm']:g}, Delta = {row['nail_spacing_mm']:.3g}"


def _design_lines(result: dict) -> list[str]:
    d = result["design"]
    grains = ", ".join(f"{g:g}" for g in d["grain_diameters_mm"])
    planes = ["no nails"] + [
        f"D = {p['nail_diameter_mm']:g} mm at Delta = {p['nail_spacing_mm']:.3g} mm"
        for p in d["planes"]
    ]
    extra = ""
    if d["runs_by_grain"]:
        extra = (
            " ("
            + ", ".join(
                f"{r['runs']} for d_g = {r['grain_diameter_mm']:g} mm" for r in d["runs_by_grain"]
            )
            + ")"
        )
    lines = [f"Scenario: {d['source']}"] if d.get("source") else []
    lines += [
        f"Design: {plural(len(d['grain_diameters_mm']), 'grain size', in_words=False)}, "
        f"d_g = {grains} mm; planes: " + "; ".join(planes),
        f"  {len(result['datasets'])} datasets, {d['runs_per_dataset']} runs per dataset{extra}: "
        f"{result['total_runs']:.0f} runs, about {result['expected_avalanches']:.0f} "
        "avalanches to weigh",
        f"  pours h0/d_g {d['h0_over_d'][0]:g}-{d['h0_over_d'][1]:g}; tilt limit "
        f"{d['max_tilt_deg']:g} deg; angle reading {d['angle_resolution_deg']:g} deg; balance "
        f"{d['balance_resolution_g']:g} g; packing-fraction sd {d['packing_fraction_sd']:g}",
    ]
    for skipped in d["skipped"]:
        lines.append(_wrap(f"left out: {skipped}", "  "))
    p = result["priors"]
    lines.append(
        f"Priors: {p['source']}; collapse slope {_n(p['collapse_slope'])}, tau {_n(p['tau'])}"
    )
    if p.get("tau_caveat"):
        caveat = (
            f"tau: {p['tau_caveat']}; give a stated prior (--tau, or priors.tau) to plan with one"
        )
        lines.append(_wrap(caveat, "  "))
    return lines


def _fast_lines(result: dict) -> list[str]:
    fast = result["fast"]
    s = fast["slope"]
    lines = [
        "",
        f"Fast answer (expected Fisher information, {result['information_runs']} simulated runs "
        "per dataset):",
    ]
    if s["identified"]:
        lines.append(
            f"  collapse slope {_n(s['value'])}: predicted sd {_n(s['sd'])}, 95% interval "
            f"+-{_n(1.959963984540054 * s['sd'])}"
        )
        lines.append(
            f"    with the planes exactly on the line: sd {_n(s['sd_tau0'])}; floor as runs "
            f"grow (tau / |x|): {_n(s['floor_sd'])}"
        )
    else:
        lines.append(f"  collapse slope: NOT IDENTIFIED: {s['reason']}")
    if fast["theta1_sd_max_deg"] is not None:
        lines.append(
            f"  theta1(Delta), every plane: largest sd {_n(fast['theta1_sd_max_deg'])} deg "
            f"({fast['theta1_worst']})"
        )
    rows = fast["parameters"]
    lines += [
        "",
        "  Predicted sd per grain size (start / stop):",
        f"  {'d_g (mm)':>9}  {'theta1 (deg)':>20}  {'theta2 (deg)':>20}  {'lambda (mm)':>22}",
    ]
    by = {
        (r["quantity"], r["grain_diameter_mm"], r["nail_spacing_mm"], r["curve"]): r for r in rows
    }
    for g in result["design"]["grain_diameters_mm"]:
        cells = []
        for q in ("theta1_deg", "theta2_deg", "lambda_mm"):
            pair = [by.get((q, g, None, c)) for c in ("start", "stop")]
            cells.append(
                " / ".join("n.i." if r is None or r["sd"] is None else _n(r["sd"], 2) for r in pair)
            )
        lines.append(f"  {g:>9g}  {cells[0]:>20}  {cells[1]:>20}  {cells[2]:>22}")
    fakir = [r for r in rows if r["quantity"] == "theta1_deg" and r["nail_spacing_mm"] is not None]
    if fakir:
        lines += [
            "",
            "  Predicted sd per fakir plane (start / stop); h_c of eq. (5) with its sd:",
            f"  {'d_g (mm)':>9}  {'plane (mm)':<20}{'theta1(Delta) (deg)':>20}  "
            f"{'h_c (mm), start':>18}  {'h_c (mm), stop':>18}",
        ]
        seen = []
        for r in fakir:
            key = (r["grain_diameter_mm"], r["nail_diameter_mm"], r["nail_spacing_mm"])
            if key in seen:
                continue
            seen.append(key)
            t1 = [by.get(("theta1_deg", key[0], key[2], c)) for c in ("start", "stop")]
            hc = [by.get(("h_c_mm", key[0], key[2], c)) for c in ("start", "stop")]
            lines.append(
                f"  {key[0]:>9g}  {_plane(r):<20}"
                + f"{' / '.join('n.i.' if x['sd'] is None else _n(x['sd'], 2) for x in t1):>20}  "
                + "  ".join(f"{_hc(x):>18}" for x in hc)
            )
        lines.append("  (n.i.: not identified; 'none': no crossover, the forest term dominates)")
    return lines


def _hc(row) -> str:
    if row is None:
        return ""
    if not row.get("crossover", True):
        return "none"
    if row["sd"] is None:
        return f"{_n(row['prior'])} (n.i.)"
    return f"{_n(row['prior'])} +- {_n(row['sd'], 2)}"


def _checked_lines(result: dict) -> list[str]:
    c = result["checked"]
    if not c:
        return ["", "Checked answer: not run (give --check N replicates)."]
    lines = [
        "",
        _wrap(
            f"Checked answer ({c['n_replicates']} replicates simulated by the bench and analysed "
            f"by {c['estimator']}; {c['n_failed']} failed):",
            "",
        ),
    ]
    for s in c["slope"]:
        lines.append(
            f"  {s['runs_per_dataset']:g} runs per dataset: collapse slope RMSE {_n(s['rmse'])} "
            f"[{_n(s['rmse_lo'])}, {_n(s['rmse_hi'])}], 95% coverage {_n(s['coverage95'], 2)} "
            f"[{_n(s['coverage95_lo'], 2)}, {_n(s['coverage95_hi'], 2)}], mean reported sd "
            f"{_n(s['mean_sd'])}, bias {_n(s['bias'], 2)}"
        )
        if s["predicted_sd"] is not None:
            where = "inside" if s["predicted_inside_rmse_interval"] else "OUTSIDE"
            lines.append(
                f"    predicted sd {_n(s['predicted_sd'])} = {_n(s['predicted_over_rmse'])} x "
                f"the RMSE: {where} its 95% interval"
            )
    a = c["agreement"]
    if a["median_predicted_over_rmse"] is not None:
        lines.append(
            f"  every scored quantity: predicted sd / RMSE median "
            f"{_n(a['median_predicted_over_rmse'])}, "
            f"range {_span(*a['range_predicted_over_rmse'])}; "
            f"{100 * a['fraction_inside_rmse_interval']:.0f}% inside the RMSE's 95% interval"
        )
    return lines


def _target_line(head: str, target: dict, reached: str) -> str:
    if target["reachable"]:
        return f"  {head}: {target['runs_per_dataset']} runs per dataset ({reached})"
    return _wrap(f"{head}: NOT REACHABLE by more runs: {target['reason']}")


def _target_lines(result: dict) -> list[str]:
    t = result["targets"]
    if not t:
        return []
    lines = ["", "Runs per dataset for a target:"]
    if "slope" in t:
        s = t["slope"]
        reached = (
            s["reachable"] and f"{s['total_runs']:.0f} runs; predicted sd {_n(s['predicted_sd'])}"
        )
        lines.append(_target_line(f"collapse slope sd <= {_n(s['target_sd'])}", s, reached))
    if "theta1" in t:
        s = t["theta1"]
        reached = s["reachable"] and f"largest predicted sd {_n(s['predicted_sd_deg'])} deg"
        head = f"theta1(Delta) sd <= {_n(s['target_sd_deg'])} deg on every plane"
        lines.append(_target_line(head, s, reached))
    return lines


def _addition_lines(result: dict) -> list[str]:
    rows = result["additions"]
    if not rows:
        return []
    lines = [
        "",
        f"Single additions, ranked by slope precision gained per run added (the first "
        f"{min(SHOWN_ADDITIONS, len(rows))} of {len(rows)}):",
        f"  {'rank':>4}  {'addition':<52}{'runs':>6}{'slope sd':>10}{'gain':>8}{'per run':>9}",
    ]
    for r in rows[:SHOWN_ADDITIONS]:
        runs = f"{r['runs_added']}" if r["runs_added"] else f"~{r['cost_runs']:.0f}*"
        gain = "n/a" if r["slope_sd_gain_pct"] is None else f"{r['slope_sd_gain_pct']:.1f}%"
        per = "n/a" if r["gain_pct_per_run"] is None else f"{r['gain_pct_per_run']:.2f}%"
        lines.append(
            f"  {r['rank']:>4}  {r['addition']:<52}{runs:>6}{_n(r['slope_sd']):>10}"
            f"{gain:>8}{per:>9}"
        )
        for note in r["notes"][:SHOWN_NOTES]:
            lines.append(_wrap(note, "        ", "! "))
        if len(r["notes"]) > SHOWN_NOTES:
            lines.append(f"        ! and {len(r['notes']) - SHOWN_NOTES} more (--json lists them)")
    if any(not r["runs_added"] for r in rows):
        lines.append(
            "  * thicker pours add avalanches, not runs: counted as the runs that would "
            "take as long"
        )
    return lines


def _limit_lines(result: dict) -> list[str]:
    lines = [
        "",
        "Limits of the data:",
        f"  EXTRAPOLATION: {'yes' if result['extrapolation'] else 'no'}",
    ]
    inside = sum(1 for c in result["limits"] if c["inside"])
    for reason in result["extrapolation_reasons"]:
        lines.append(_wrap(reason, "  ", "- "))
    lines.append(f"  ({inside} other checks inside the data's ranges)")
    if result["not_identified"]:
        lines += ["", "Not identified by this design:"]
        by_reason: dict[str, dict[str, list[str]]] = {}
        for r in result["not_identified"]:
            where = by_reason.setdefault(r["reason"], {})
            place, _, curve = r["where"].rpartition(", ")
            name = QUANTITY_NAMES.get(r["quantity"], r["quantity"])
            where.setdefault(place or r["where"], [])
            entry = f"{name} ({curve})" if place else name
            if entry not in where[place or r["where"]]:
                where[place or r["where"]].append(entry)
        for reason, places in by_reason.items():
            lines.append(_wrap(reason, "  ", "- "))
            for place, names in places.items():
                lines.append(_wrap(f"{place}: {', '.join(names)}", "      "))
    return lines


def format_text(result: dict, seconds: dict | None = None) -> str:
    """The plan as a person reads it; ``seconds``: wall times to quote ({fast, checked})."""
    title = f"Plan: {result['description']}" if result["description"] else "Plan"
    lines = [title, *_design_lines(result), "", _wrap(result["basis"], "")]
    lines += _fast_lines(result) + _checked_lines(result) + _target_lines(result)
    lines += _addition_lines(result) + _limit_lines(result)
    if seconds:
        parts = [f"{k} {v:.2f} s" for k, v in seconds.items() if v is not None and math.isfinite(v)]
        lines += ["", "Wall time: " + ", ".join(parts)]
    return "\n".join(lines) + "\n"
