# Stage "manuscript": latexmk over manuscript/ with the generated tables, macros and figures.


rule manuscript:
    input:
        code=code("manuscript"),
        # the template of the workflow, its generated inputs from the run's results/
        tex=workflow_file("manuscript/manuscript.tex"),
        tables=expand("results/tex/{name}.tex", name=TEX_TABLES),
        figures=expand("results/figures/{figure}.pdf", figure=PAPER_FIGURES),
    output:
        report(
            "results/manuscript/manuscript.pdf",
            caption="../report/manuscript.rst",
            category="Manuscript",
        ),
    log:
        "logs/manuscript.log",
    benchmark:
        "logs/benchmarks/manuscript.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        # latexmk's working files hold absolute paths and mtimes: kept out of results/.
        workdir="logs/manuscript_build",
    script:
        "../scripts/manuscript.py"
