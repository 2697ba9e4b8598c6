"""One dataset given as balance traces: its avalanches detected, written as the event table the
fits read, with every detection's details, the closure of each run and the dataset's detection
QC (a dataset that fails it is named in the job's log)."""

import logging
from pathlib import Path

from fakirplane.contracts import DETECTIONS, TRACE_RUNS
from fakirplane.io.events import format_avalanches
from fakirplane.io.files import write_json, write_table, write_text
from fakirplane.io.script import run_script
from fakirplane.science.detection.choice import detection_of
from fakirplane.science.detection.qc import detection_qc
from fakirplane.traces import load_traces_dataset

log = logging.getLogger("fakirplane")


def main(snakemake):
    folder = Path(snakemake.input.metadata).parent
    dataset = load_traces_dataset(folder, snakemake.params.settings)
    detections, runs, lag = dataset.detection
    chosen = detection_of(snakemake.params.settings)
    qc = detection_qc(detections, runs, lag, chosen.flagged, dict(chosen.qc))
    if lag["lag_source"] == "estimated":
        log.info(
            "dataset %s: balance lag estimated from its traces, %.3f s (sd %.3f s, %d avalanches)",
            folder.name,
            lag["lag_s"],
            lag["lag_sd_s"],
            lag["lag_episodes"],
        )
    if not qc["passed"]:
        log.warning(
            "dataset %s fails its detection QC: %s; look at its check figure "
            "(results/figures/traces/)",
            folder.name,
            "; ".join(qc["reasons"]),
        )
    write_table(snakemake.output.detections, detections, DETECTIONS)
    write_table(snakemake.output.runs, runs, TRACE_RUNS)
    write_json(snakemake.output.qc, {"dataset": folder.name, **qc})
    write_text(snakemake.output.events, format_avalanches(dataset.events, dataset.metadata))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
