"""Compare the reproduced numbers with config/published.yaml; fail on any out of tolerance."""

import sys

import yaml

from fakirplane.fileio import read_csv, read_json, run_script, write_csv
from fakirplane.validate import failures_message, validation_table


def main(snakemake):
    with open(snakemake.input.published, encoding="utf-8") as handle:
        published = yaml.safe_load(handle)
    table = validation_table(
        published, read_csv(snakemake.input.fits), read_json(snakemake.input.collapse)
    )
    if snakemake.params.enforce and not table["pass"].all():
        print(failures_message(table), file=sys.stderr)
        sys.exit(1)
    write_csv(snakemake.output[0], table)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
