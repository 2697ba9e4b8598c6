"""One series (a grain size): thickness and mass balance of its datasets, the likelihood of all
its planes (the reported fits), and the paper's least-squares fits beside it."""

import logging
from pathlib import Path

from fakirplane.analysis import fit_options, fit_series, fits_messages, with_detection_qc
from fakirplane.contracts import POINTS, QC
from fakirplane.errors import InputError
from fakirplane.io.files import read_json, write_json, write_table
from fakirplane.io.logs import dataset_row, load_dataset
from fakirplane.io.script import run_script


def main(snakemake):
    datasets, problems = {}, []
    inputs = zip(snakemake.input.metadata, snakemake.input.events, strict=True)
    for metadata_path, events_path in inputs:
        try:
            dataset = load_dataset(Path(metadata_path).parent, events_file=events_path)
        except InputError as error:
            problems += error.problems
            continue
        datasets[dataset.id] = dataset
    if problems:
        raise InputError(problems, title=f"cannot load the datasets of {snakemake.params.series}")
    p = snakemake.params
    points, qc, fits = fit_series(
        p.groups,
        datasets,
        p.warn_fraction,
        p.error_fraction,
        law=p.law,
        packing_sd=p.packing_sd,
        run_effects=p.run_effects,
        **fit_options(p.uncertainty),
    )
    # each traces dataset's detection QC (the detect job's), carried onto its fit group
    qcs = {Path(path).parent.name: read_json(path) for path in snakemake.input.detection_qc}
    fits = with_detection_qc(fits, p.groups, qcs)
    fits = {
        "series": p.series,
        **fits,
        "datasets": [dataset_row(datasets[d]) for g in p.groups.values() for d in g["datasets"]],
    }
    for line in fits_messages(fits, p.run_effects):
        logging.getLogger("fakirplane").warning("%s", line)
    write_table(snakemake.output.qc, qc, QC)
    write_table(snakemake.output.points, points, POINTS)
    write_json(snakemake.output.fits, fits)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
