"""The planner's scenario of the datasets' own design (checkpoint planning_scenario), for a
config that names none: read from the fits and points of the build, with the config's number
of checked replicates (planning.data_check_replicates)."""

import pandas as pd

from fakirplane import bench
from fakirplane.contracts import FITS, POINTS
from fakirplane.io.files import read_table, write_json
from fakirplane.io.script import run_script
from fakirplane.study.design_from_data import scenario_from_data


def main(snakemake):
    points = pd.concat([read_table(p, POINTS) for p in snakemake.input.points])
    fits = read_table(snakemake.input.fits, FITS)
    scenario = scenario_from_data(fits, points, bench.DEFAULTS["angle_resolution_deg"])
    scenario["check_replicates"] = int(snakemake.params.check_replicates)
    write_json(snakemake.output[0], scenario)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
