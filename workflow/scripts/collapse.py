"""Every series gathered into the tables (fits, the paper's fits, model comparison, datasets),
then the collapse of the fakir planes onto D d_g / Delta^2, the per-spacing slopes, h_s and the
critical height: the reported collapse (the likelihood's planes) and the paper's; and the
planner's priors."""

import logging

from fakirplane import analysis, gather
from fakirplane.contracts import (
    COLLAPSE_POINTS,
    CRITICAL_HEIGHT,
    DATASETS,
    FITS,
    FITS_TWO_STAGE,
    MODEL_COMPARISON,
    MODEL_RESIDUALS,
    POINTS,
)
from fakirplane.io.files import read_json, read_table, write_json, write_table
from fakirplane.io.logs import datasets_frame
from fakirplane.io.script import run_script


def main(snakemake):
    bundles = [read_json(p) for p in snakemake.input.fits]
    paths = zip(bundles, snakemake.input.points, strict=True)
    points = {b["series"]: read_table(p, POINTS) for b, p in paths}
    out, p = snakemake.output, snakemake.params
    fits = gather.fits_table(gather.group_results(bundles))
    two_stage = gather.fits_table(gather.two_stage_results(bundles))
    comparison, residuals = gather.model_comparison_tables(bundles, points)
    rows = sorted((r for b in bundles for r in b["datasets"]), key=lambda r: r["dataset"])
    write_table(out.fits, fits, FITS)
    write_table(out.fits_two_stage, two_stage, FITS_TWO_STAGE)
    write_table(out.model_comparison, comparison, MODEL_COMPARISON)
    write_table(out.residuals, residuals, MODEL_RESIDUALS)
    write_table(out.datasets, datasets_frame(rows), DATASETS)
    collapse_points, summary, critical = analysis.collapse(
        fits,
        alpha=p.alpha,
        alpha_sd=p.alpha_sd,
        inputs=analysis.collapse_inputs(bundles),
        structure=p.scatter,
        interval=p.interval,
    )
    for line in analysis.collapse_notes(summary):
        logging.getLogger("fakirplane").warning("%s", line)
    _, summary_two_stage, _ = analysis.collapse(two_stage, alpha=p.alpha, alpha_sd=p.alpha_sd)
    write_table(out.points, collapse_points, COLLAPSE_POINTS)
    write_json(out.summary, summary)
    write_json(out.priors, analysis.planner_priors(fits, summary))
    write_json(out.summary_two_stage, summary_two_stage)
    write_table(out.critical, critical, CRITICAL_HEIGHT)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
