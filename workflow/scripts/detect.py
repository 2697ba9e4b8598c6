"""One dataset given as balance traces: its avalanches detected, written as the event table the
fits read, with every detection's details and the closure of each run."""

from pathlib import Path

from fakirplane.contracts import DETECTIONS, TRACE_RUNS
from fakirplane.io.events import format_avalanches
from fakirplane.io.files import write_table, write_text
from fakirplane.io.script import run_script
from fakirplane.traces import load_traces_dataset


def main(snakemake):
    folder = Path(snakemake.input.metadata).parent
    dataset = load_traces_dataset(folder, snakemake.params.settings)
    detections, runs = dataset.detection
    write_table(snakemake.output.detections, detections, DETECTIONS)
    write_table(snakemake.output.runs, runs, TRACE_RUNS)
    write_text(snakemake.output.events, format_avalanches(dataset.events, dataset.metadata))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
