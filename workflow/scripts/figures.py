"""Draw one figure of the paper: vector PDF, PNG and the CSV of the plotted numbers."""

import pandas as pd

from fakirplane import figures, forest
from fakirplane.fileio import read_csv, read_json, run_script
from fakirplane.fits import group_fits_table


def _fit_inputs(snakemake):
    results = [read_json(p) for p in snakemake.input.fits]
    metadata = {d: meta for r in results for d, meta in r["metadata"].items()}
    return group_fits_table(results), metadata


def main(snakemake):
    name = snakemake.params.figure
    if name == "fig1":
        fig, data = figures.fig1(snakemake.params.geometry)
    elif name in ("fig2", "fig4"):
        fits, metadata = _fit_inputs(snakemake)
        points = pd.concat([read_csv(p) for p in snakemake.input.points], ignore_index=True)
        if name == "fig2":
            fig, data = figures.fig2(points, metadata, fits, snakemake.params.grains_mm)
        else:
            fig, data = figures.fig4(points, metadata, fits, snakemake.params.grain_mm)
    elif name == "fig3":
        fig, data = figures.fig3(_fit_inputs(snakemake)[0])
    elif name in ("fig5", "fig6"):
        draw = getattr(figures, name)
        fig, data = draw(read_csv(snakemake.input.points), read_json(snakemake.input.summary))
    elif name == "fig7":
        fig, data = figures.fig_hc(
            read_csv(snakemake.input.critical), read_json(snakemake.input.summary)
        )
    elif name == "model_residuals":
        fig, data = figures.fig_residuals(read_csv(snakemake.input.residuals))
    elif name == "fig8":
        result = read_json(snakemake.input.scenario[0])
        fig, data = forest.forest_figure(result), forest.figure_data(result)
    else:
        raise ValueError(f"no figure named {name!r}")
    figures.save_figure(fig, snakemake.output.pdf, snakemake.output.png)
    figures.write_figure_data(data, snakemake.output.csv)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
