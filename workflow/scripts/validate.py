"""Compare the reproduced numbers with a validation file (the paper's, config/published.yaml, or
one's own); fail on any out of tolerance."""

import sys

from fakirplane.contracts import FITS, FITS_TWO_STAGE, VALIDATION
from fakirplane.io.files import read_json, read_table, write_table
from fakirplane.io.script import run_script
from fakirplane.validate import failures_message, load_validation_file, validation_table


def main(snakemake):
    source = snakemake.params.source
    table = validation_table(
        load_validation_file(snakemake.input.published),
        read_table(snakemake.input.fits, FITS),
        read_json(snakemake.input.collapse),
        two_stage_fits=read_table(snakemake.input.fits_two_stage, FITS_TWO_STAGE),
        two_stage_collapse=read_json(snakemake.input.collapse_two_stage),
        source=source,
    )
    if snakemake.params.enforce and not table["pass"].all():
        print(failures_message(table, source), file=sys.stderr)
        sys.exit(1)
    write_table(snakemake.output[0], table, VALIDATION)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
