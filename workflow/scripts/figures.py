"""Draw one figure: vector PDF, PNG and the CSV of the plotted numbers, by its declaration
(fakirplane.report.figures)."""

from fakirplane import contracts
from fakirplane.io.files import save_figure, write_table
from fakirplane.io.script import run_script
from fakirplane.report import style
from fakirplane.report.figures import figure


def main(snakemake):
    spec = figure(snakemake.wildcards.figure)
    files = {
        role: value if isinstance(value, str) else list(value)
        for role, value in snakemake.input.items()
        if role != "code"
    }
    fig, data = spec.draw(files, snakemake.params.settings)
    save_figure(fig, snakemake.output.pdf, snakemake.output.png, rc=style.STYLE)
    write_table(snakemake.output.csv, data, getattr(contracts, spec.data))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
