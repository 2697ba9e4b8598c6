"""Fit both curves (start, stop) of one fit group; fakir planes hold theta2 and lambda."""

import pandas as pd

from fakirplane.fileio import read_csv, read_json, run_script, write_json
from fakirplane.fits import fit_group


def main(snakemake):
    metadata = snakemake.params.metadata
    points = pd.concat([read_csv(path) for path in snakemake.input.points], ignore_index=True)
    reference = (
        read_json(snakemake.input.reference) if "reference" in snakemake.input.keys() else None
    )
    options = snakemake.params.uncertainty
    result = fit_group(
        snakemake.params.group,
        metadata,
        points,
        reference=reference,
        law=snakemake.params.law,
        method=options["method"],
        seed=options.get("seed", 0),
        n_boot=options.get("n_boot", 1000),
        steps=options.get("emcee_steps", 2000),
    )
    write_json(snakemake.output[0], result)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
