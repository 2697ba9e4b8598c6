"""Render the LaTeX tables and the macros file of every number the manuscript quotes."""

from pathlib import Path

import pandas as pd

from fakirplane import __version__
from fakirplane.contracts import CRITICAL_HEIGHT, DATASETS, FITS, MODEL_COMPARISON, VALIDATION
from fakirplane.io.files import read_json, read_table, write_text
from fakirplane.io.script import run_script
from fakirplane.report import tex_tables
from fakirplane.report.macros import manuscript_values, render_macros
from fakirplane.validate import load_validation_file


def main(snakemake):
    inp = snakemake.input
    fits = read_table(inp.fits, FITS)
    # No validation table: the datasets are not the paper's and nothing was asked to compare.
    compared = len(inp.validation) > 0
    validation = (
        read_table(inp.validation[0], VALIDATION)
        if compared
        else pd.DataFrame(columns=list(VALIDATION.columns))
    )
    model_comparison = read_table(inp.model_comparison, MODEL_COMPARISON)
    datasets = read_table(inp.datasets, DATASETS)
    published = load_validation_file(inp.published)
    values = manuscript_values(
        fits=fits,
        collapse=read_json(inp.collapse),
        critical=read_table(inp.critical, CRITICAL_HEIGHT),
        validation=validation,
        model_comparison=model_comparison,
        two_stage=read_json(inp.two_stage),
        datasets=datasets,
        published=published,
        forest_results={Path(p).stem: read_json(p) for p in inp.forest},
        settings={
            **snakemake.params.config_values,
            "design": snakemake.params.design,
            "software_version": __version__,
        },
        study=snakemake.params.study,
    )
    rendered = {
        "macros": render_macros(values),
        "fits_table": tex_tables.render_fits_table(fits),
        "validation_table": tex_tables.render_validation_table(
            validation,
            compared,
            own_file=snakemake.params.design["validation_file"],
            own_cite=published.get("cite"),
        ),
        "model_comparison_table": tex_tables.render_model_comparison_table(model_comparison),
        "datasets_table": tex_tables.render_datasets_table(tex_tables.dataset_records(datasets)),
        "estimators_table": tex_tables.render_estimators_table(snakemake.params.study["rows"]),
        "plane_coverage_table": tex_tables.render_plane_coverage_table(
            snakemake.params.study["rows"]
        ),
    }
    if set(rendered) != set(snakemake.params.names):
        raise RuntimeError(f"tables to write {snakemake.params.names}, rendered {list(rendered)}")
    for name, path in zip(snakemake.params.names, snakemake.output, strict=True):
        write_text(path, rendered[name])


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
