"""One chunk of a planning scenario's checked answer (rule planning_check): replicates of the
design simulated by the virtual bench and analysed by the reported estimator."""

import logging

from fakirplane import bench
from fakirplane.contracts import PLANNING_RECORDS
from fakirplane.io.files import read_json, write_table
from fakirplane.io.script import run_script
from fakirplane.study.design import check_design
from fakirplane.study.design_check import check_chunk

log = logging.getLogger("fakirplane")


def main(snakemake):
    w, p = snakemake.wildcards, snakemake.params
    design = check_design(p.scenario, bench.DEFAULTS, read_json(snakemake.input.joint), p.where)
    log.info("%s, %s runs per dataset: replicates %s", w.scenario, w.runs, p.replicates)
    records = check_chunk(design.with_runs(int(w.runs)), p.replicates, p.seed)
    for message in sorted(set(records["error"]) - {""}):
        log.warning("failed replicate: %s", message)
    write_table(snakemake.output[0], records, PLANNING_RECORDS)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
