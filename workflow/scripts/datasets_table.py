"""List every dataset with its grain size, plane, synthetic flag and raw-file checksums."""

from fakirplane.data import datasets_table
from fakirplane.fileio import run_script, write_csv


def main(snakemake):
    write_csv(
        snakemake.output[0],
        datasets_table(snakemake.input.metadata, snakemake.input.events, snakemake.params.datasets),
    )


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
