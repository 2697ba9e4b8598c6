"""Collapse of the fakir fits onto D d_g / Delta^2; per-spacing slopes; h_s; critical height."""

from fakirplane.collapse import collapse_points, collapse_summary, critical_height
from fakirplane.fileio import read_csv, run_script, write_csv, write_json


def main(snakemake):
    fits = read_csv(snakemake.input.fits)
    points = collapse_points(fits)
    alpha, alpha_sd = snakemake.params.alpha, snakemake.params.alpha_sd
    write_csv(snakemake.output.points, points)
    write_json(snakemake.output.summary, collapse_summary(points, alpha=alpha, alpha_sd=alpha_sd))
    write_csv(snakemake.output.critical, critical_height(fits, alpha=alpha))


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
