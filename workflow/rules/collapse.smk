# Stage "collapse": delta tan(theta1) against D d_g / Delta^2, per-spacing slopes, h_s and h_c.


# Tiny aggregation steps: on a cluster they run on the submitting node, no queue wait.
localrules:
    collapse,


rule collapse:
    input:
        code=code("collapse"),
        fits="results/tables/fits.csv",
    output:
        summary=report(
            "results/collapse.json", caption="../report/collapse.rst", category="Model"
        ),
        points="results/tables/collapse_points.csv",
        critical=report(
            "results/tables/critical_height.csv",
            caption="../report/critical_height.rst",
            category="Tables",
        ),
    log:
        "logs/collapse.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    params:
        alpha=config["collapse"]["alpha"],
        alpha_sd=config["collapse"]["alpha_sd"],
    script:
        "../scripts/collapse.py"
