"""The experiment planner: one scenario's plan, its precision table and figure (rule plan), with
the checked replicates of rule planning_check (the scenario of the config, or the datasets' own
design, derived by checkpoint planning_scenario, where the config names none)."""

import logging

import pandas as pd

from fakirplane import bench
from fakirplane.contracts import PLANNING_PRECISION, PLANNING_RECORDS
from fakirplane.io.files import read_json, read_table, save_figure, write_table, write_text
from fakirplane.io.script import run_script
from fakirplane.report.planning_figure import planning_figure
from fakirplane.report.planning_text import format_text, result_to_json
from fakirplane.report.style import STYLE
from fakirplane.study.design import check_design
from fakirplane.study.planning import plan, precision_table

log = logging.getLogger("fakirplane")


def main(snakemake):
    scenario, where = snakemake.params.scenario, snakemake.params.where
    design = check_design(scenario, bench.DEFAULTS, read_json(snakemake.input.joint), where)
    frames = [read_table(f, PLANNING_RECORDS) for f in snakemake.input.checks]
    records = pd.concat(frames, ignore_index=True) if frames else None
    if records is not None:
        for column in ("error", "curve"):
            records[column] = records[column].fillna("").astype(str)
    result = plan(
        design,
        snakemake.params.seed,
        scenario.get("target_slope_sd"),
        scenario.get("target_theta1_sd_deg"),
        records,
    )
    out = snakemake.output
    write_text(out.json, result_to_json(result))
    write_table(out.csv, precision_table(result), PLANNING_PRECISION)
    save_figure(planning_figure(result)[0], out.pdf, rc=STYLE)
    log.info("%s", format_text(result))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
