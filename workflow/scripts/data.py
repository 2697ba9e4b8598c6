"""Validate one dataset's raw logs; write its thickness points and mass-balance QC table."""

from pathlib import Path

from fakirplane.data import load_dataset, mass_balance, mass_balance_problems, thickness_points
from fakirplane.errors import InputError
from fakirplane.fileio import run_script, write_csv


def main(snakemake):
    dataset = load_dataset(Path(snakemake.input.metadata).parent)
    qc = mass_balance(
        dataset,
        warn_fraction=snakemake.params.warn_fraction,
        error_fraction=snakemake.params.error_fraction,
    )
    problems = mass_balance_problems(dataset, qc)
    if problems:
        raise InputError(problems, title="mass balance does not close")
    write_csv(snakemake.output.qc, qc)
    write_csv(snakemake.output.points, thickness_points(dataset))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
