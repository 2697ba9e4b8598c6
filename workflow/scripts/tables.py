"""Render the LaTeX tables and the macros file of every number the manuscript quotes."""

from pathlib import Path

import yaml

from fakirplane import __version__, tables
from fakirplane.fileio import read_csv, read_json, run_script, write_text
from fakirplane.manuscript import MACROS


def main(snakemake):
    inp = snakemake.input
    fits = read_csv(inp.fits)
    validation = read_csv(inp.validation)
    model_comparison = read_csv(inp.model_comparison)
    datasets = read_csv(inp.datasets)
    with open(inp.published, encoding="utf-8") as handle:
        published = yaml.safe_load(handle)
    values = tables.manuscript_macros(
        fits=fits,
        collapse=read_json(inp.collapse),
        critical=read_csv(inp.critical),
        validation=validation,
        model_comparison=model_comparison,
        joint=read_json(inp.joint),
        datasets=datasets,
        published=published,
        forest_results={Path(p).stem: read_json(p) for p in inp.forest},
        settings={**snakemake.params.config_values, "software_version": __version__},
        joint_rmse_ratio=snakemake.params.study["joint_rmse_ratio"],
    )
    rendered = {
        "macros": tables.render_macros(values, required=MACROS),
        "fits_table": tables.render_fits_table(fits),
        "validation_table": tables.render_validation_table(validation),
        "model_comparison_table": tables.render_model_comparison_table(model_comparison),
        "datasets_table": tables.render_datasets_table(tables.dataset_records(datasets)),
    }
    for name, path in zip(snakemake.params.names, snakemake.output, strict=True):
        write_text(path, rendered[name])


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
