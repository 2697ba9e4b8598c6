# Stage "figures": one rule per figure, each asking only for what it plots, so that
# `snakemake results/figures/fig4.pdf` runs just the jobs of the d_g = 0.75 mm datasets.


rule fig1:
    input:
        code=code("figures"),
    output:
        **figure_outputs("fig1", "fig1"),
    log:
        "logs/figures/fig1.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig1",
        geometry=config["figures"]["schematic"],
    script:
        "../scripts/figures.py"


rule fig2:
    input:
        code=code("figures"),
        points=points_files(fig2_groups()),
        fits=fit_files(fig2_groups()),
    output:
        **figure_outputs("fig2", "fig2"),
    log:
        "logs/figures/fig2.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig2",
        grains_mm=config["figures"]["fig2_grain_diameters_mm"],
        law=config["law"],
    script:
        "../scripts/figures.py"


rule fig3:
    input:
        code=code("figures"),
        fits=fit_files(CATALOG.bottom_groups()),
    output:
        **figure_outputs("fig3", "fig3"),
    log:
        "logs/figures/fig3.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig3",
    script:
        "../scripts/figures.py"


rule fig4:
    input:
        code=code("figures"),
        points=points_files(fig4_groups()),
        fits=fit_files(fig4_groups()),
    output:
        **figure_outputs("fig4", "fig4"),
    log:
        "logs/figures/fig4.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig4",
        grain_mm=config["figures"]["fig4_grain_diameter_mm"],
        law=config["law"],
    script:
        "../scripts/figures.py"


rule fig5:
    input:
        code=code("figures"),
        points="results/tables/collapse_points.csv",
        summary="results/collapse.json",
    output:
        **figure_outputs("fig5", "fig5"),
    log:
        "logs/figures/fig5.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig5",
    script:
        "../scripts/figures.py"


rule fig6:
    input:
        code=code("figures"),
        points="results/tables/collapse_points.csv",
        summary="results/collapse.json",
    output:
        **figure_outputs("fig6", "fig6"),
    log:
        "logs/figures/fig6.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig6",
    script:
        "../scripts/figures.py"


rule fig7:
    input:
        code=code("figures"),
        critical="results/tables/critical_height.csv",
        summary="results/collapse.json",
    output:
        **figure_outputs("fig7", "fig7"),
    log:
        "logs/figures/fig7.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig7",
        alpha=config["collapse"]["alpha"],
    script:
        "../scripts/figures.py"


rule fig8:
    input:
        code=code("forest"),
        scenario=expand(
            "results/forest/{scenario}.json", scenario=forest_scenarios()[:1]
        ),
    output:
        **figure_outputs("fig8", "fig8"),
    log:
        "logs/figures/fig8.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="fig8",
    script:
        "../scripts/figures.py"


rule fig_residuals:
    input:
        residuals="results/tables/model_residuals.csv",
        code=code("figures"),
    output:
        **figure_outputs("model_residuals", "model_residuals"),
    log:
        "logs/figures/model_residuals.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="model_residuals",
    script:
        "../scripts/figures.py"
