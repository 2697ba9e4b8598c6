"""One forest design scenario: the stability gained from a forest of trunks or piles."""

from fakirplane import forest
from fakirplane.fileio import read_csv, read_json, run_script, write_text


def main(snakemake):
    fits = read_csv(snakemake.input.fits)
    reference = forest.reference_dataset(fits, snakemake.params.reference_grain_mm)
    bottom = forest.bottom_from_fits(fits, reference, where=str(snakemake.input.fits))
    collapse = read_json(snakemake.input.collapse)
    scenario = {
        **snakemake.params.scenario,
        "alpha": snakemake.params.alpha,
        "alpha_sd": snakemake.params.alpha_sd,
    }
    result = forest.scenario_result(scenario, bottom, collapse, where=snakemake.wildcards.scenario)
    write_text(snakemake.output.json, forest.result_to_json(result))
    forest.save_figure(forest.forest_figure(result), snakemake.output.pdf)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
