"""One forest design scenario: the stability gained from a forest of trunks or piles (rule
forest), or its figure (rule forest_figure)."""

from fakirplane.analysis import forest_scenario
from fakirplane.io.files import read_json, write_text
from fakirplane.io.script import run_script
from fakirplane.report.forest_text import result_to_json


def scenario(snakemake):
    p = snakemake.params
    result = forest_scenario(
        p.scenario,
        [read_json(f) for f in snakemake.input.fits],
        read_json(snakemake.input.collapse),
        p.reference_grain_mm,
        p.alpha,
        p.alpha_sd,
        where=snakemake.wildcards.scenario,
    )
    write_text(snakemake.output.json, result_to_json(result))


def figure(snakemake):
    # Imported here: only the figure job needs matplotlib.
    from fakirplane.io.files import save_figure
    from fakirplane.report.forest_figure import forest_figure

    save_figure(forest_figure(read_json(snakemake.input.result)), snakemake.output.pdf)


def main(snakemake):
    (figure if snakemake.rule == "forest_figure" else scenario)(snakemake)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
