"""The check figure of one dataset given as traces: every run's trace with the detected
avalanches marked, and its detection QC's verdict."""

from pathlib import Path

from fakirplane.contracts import DETECTIONS, TRACE_RUNS
from fakirplane.io.files import read_json, read_table, save_figure
from fakirplane.io.script import run_script
from fakirplane.io.traces import read_traces
from fakirplane.report.detect_figure import fig_traces


def main(snakemake):
    folder = Path(snakemake.input.metadata).parent
    _, traces, _ = read_traces(folder)
    fig = fig_traces(
        folder.name,
        traces,
        read_table(snakemake.input.detections, DETECTIONS),
        read_table(snakemake.input.runs, TRACE_RUNS),
        read_json(snakemake.input.qc),
    )
    save_figure(fig, png_path=snakemake.output.png)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
