"""One fit over every point of every dataset, the collapse slope included as a parameter."""

import pandas as pd

from fakirplane.fileio import read_csv, run_script, write_json
from fakirplane.fits import joint_fit_groups


def main(snakemake):
    points = pd.concat([read_csv(p) for p in snakemake.input.points], ignore_index=True)
    write_json(
        snakemake.output[0],
        joint_fit_groups(points, snakemake.params.metadata, law=snakemake.params.law),
    )


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
