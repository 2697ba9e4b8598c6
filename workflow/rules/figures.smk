# Stage "figures": one rule, one job per figure, each asking only for what it plots (its
# declaration in fakirplane.report.figures gives its inputs, settings and caption), so that
# a single figure's target runs just the jobs of the series it draws.


rule figure:
    input:
        unpack(figure_inputs),
    output:
        pdf=report(
            "results/figures/{figure}.pdf",
            caption="../report/figure.rst",
            category="Figures",
        ),
        png="results/figures/{figure}.png",
        csv="results/figures/{figure}.csv",
    log:
        "logs/figures/{figure}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        figure="{figure}",
        settings=figure_settings,
        caption=figure_caption,
    script:
        "../scripts/figures.py"
