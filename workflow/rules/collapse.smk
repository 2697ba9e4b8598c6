# Stage "collapse": every series gathered into the tables (fits, model comparison, datasets),
# then delta tan(theta1) against D d_g / Delta^2, the per-spacing slopes, h_s and h_c: the
# reported collapse (the likelihood's planes, GLS with their scatter) and the paper's
# (its least-squares fits, a weighted line).
#
# A checkpoint, so that Snakemake re-evaluates the jobs after it once it has run: a table it
# rewrites with the same content (the collapse, when a dataset without nails is added) then
# redraws no figure, since Snakemake compares the checksums of small inputs with those it
# recorded.


checkpoint collapse:
    input:
        code=code("collapse"),
        points=series_files(SERIES, "points.csv"),
        fits=series_files(SERIES, "fits.json"),
    output:
        fits=report(
            "results/tables/fits.csv", caption="../report/fits.rst", category="Tables"
        ),
        fits_two_stage="results/tables/fits_two_stage.csv",
        model_comparison=report(
            "results/tables/model_comparison.csv",
            caption="../report/model_comparison.rst",
            category="Tables",
        ),
        residuals="results/tables/model_residuals.csv",
        datasets=report(
            "results/tables/datasets.csv",
            caption="../report/datasets.rst",
            category="Tables",
        ),
        summary=report(
            "results/collapse.json", caption="../report/collapse.rst", category="Model"
        ),
        summary_two_stage="results/collapse_two_stage.json",
        # The planner's priors (every grain size's bottom curves): apart from the collapse, so
        # that a grain size without nails leaves collapse.json, and its figures, unchanged.
        priors="results/priors.json",
        points="results/tables/collapse_points.csv",
        critical=report(
            "results/tables/critical_height.csv",
            caption="../report/critical_height.rst",
            category="Tables",
        ),
    log:
        "logs/collapse.log",
    # A tiny aggregation step: on a cluster it runs on the submitting node, no queue wait.
    localrule: True
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        alpha=config["collapse"]["alpha"],
        alpha_sd=config["collapse"]["alpha_sd"],
        scatter=config["collapse"]["scatter"],
        interval=config["collapse"]["interval"],
    script:
        "../scripts/collapse.py"
