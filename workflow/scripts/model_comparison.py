"""Fit both stability laws to every dataset without nails and compare them (AIC, BIC)."""

import pandas as pd

from fakirplane.fileio import read_csv, run_script, write_csv
from fakirplane.fits import model_comparison_table


def main(snakemake):
    points = pd.concat([read_csv(p) for p in snakemake.input.points], ignore_index=True)
    table, residuals = model_comparison_table(points, snakemake.params.metadata)
    write_csv(snakemake.output[0], table)
    write_csv(snakemake.output.residuals, residuals)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
