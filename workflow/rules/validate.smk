# Stage "validate": the reproduced numbers against a validation file: the paper's numbers
# (config/published.yaml of the workflow) or one's own (config key "published").


rule validate:
    input:
        code=code("validate"),
        fits="results/tables/fits.csv",
        collapse="results/collapse.json",
        fits_two_stage="results/tables/fits_two_stage.csv",
        collapse_two_stage="results/collapse_two_stage.json",
        published=PUBLISHED,
    output:
        report(
            "results/validation.csv",
            caption="../report/validation.rst",
            category="Validation",
        ),
    log:
        "logs/validate.log",
    # A tiny aggregation step: on a cluster it runs on the submitting node, no queue wait.
    localrule: True
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        enforce=FLAGS["validate"],
        source=validation_file_name,
    script:
        "../scripts/validate.py"
