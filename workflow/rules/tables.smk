# Stage "tables": LaTeX tables and the macros file holding every number the manuscript quotes.


from fakirplane.domain import datasets_are_the_papers
from fakirplane.study.plan import manuscript_values as study_manuscript_values
from fakirplane.report.manuscript import TEX_TABLES


rule tables:
    input:
        code=code("tables"),
        fits="results/tables/fits.csv",
        collapse="results/collapse.json",
        critical="results/tables/critical_height.csv",
        # none where nothing is compared (domain.compares_with_paper): the table says so
        validation=VALIDATION_TABLE,
        model_comparison="results/tables/model_comparison.csv",
        two_stage="results/collapse_two_stage.json",
        datasets="results/tables/datasets.csv",
        forest=expand("results/forest/{scenario}.json", scenario=forest_scenarios()),
        published=PUBLISHED,
    output:
        expand("results/tex/{name}.tex", name=TEX_TABLES),
    log:
        "logs/tables.log",
    # A tiny aggregation step: on a cluster it runs on the submitting node, no queue wait.
    localrule: True
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        names=TEX_TABLES,
        # Read at parse time: the committed study tables are sources, never remade by this build.
        study=study_manuscript_values(committed_study_table("collapse_estimators.csv")),
        # what the text may claim of the design (report.design_macros)
        design={
            # a validation table is made (domain.compares_with_paper) ...
            "validation_table": bool(VALIDATION_TABLE),
            # ... of the paper's numbers, or of a validation file of the project's own
            "compares_with_paper": bool(VALIDATION_TABLE) and not OWN_VALIDATION_FILE,
            "validation_file": PUBLISHED_NAME if OWN_VALIDATION_FILE else None,
            "paper_design": datasets_are_the_papers(CATALOG),
            # what the figures draw: the captions are written from it (report.captions)
            "caption_facts": FIGURE_CONTEXT.caption_facts(),
        },
        config_values={
            "law": config["law"],
            "uncertainty_method": config["uncertainty"]["method"],
            "alpha": config["collapse"]["alpha"],
            "alpha_sd": config["collapse"]["alpha_sd"],
        },
    script:
        "../scripts/tables.py"
