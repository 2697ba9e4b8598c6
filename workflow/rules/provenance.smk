# Stage "provenance": every figure and table mapped to the SHA-256 of its inputs, the config
# values used and the code version.


rule provenance:
    input:
        raw=[RAW / d / f for d in DATASETS for f in (METADATA_FILE, EVENTS_FILE)],
        results=[
            "results/tables/fits.csv",
            "results/collapse.json",
            "results/tables/critical_height.csv",
            "results/validation.csv",
        ]
        + expand("results/figures/{figure}.csv", figure=FIGURES),
    output:
        "results/provenance.json",
    params:
        config=config,
    log:
        "logs/provenance.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/provenance.py"
