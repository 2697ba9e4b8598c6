"""Gather every fit group's JSON into results/tables/fits.csv."""

from fakirplane.fileio import read_json, run_script, write_csv
from fakirplane.fits import group_fits_table


def main(snakemake):
    write_csv(snakemake.output[0], group_fits_table([read_json(p) for p in snakemake.input.fits]))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
