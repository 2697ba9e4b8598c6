# Stage "provenance": every figure and table mapped to the SHA-256 of the raw files behind it,
# the config values used and the code version.


rule provenance:
    input:
        code=code("provenance"),
        raw=raw_files_of(GROUPS),
        results=list(provenance_map()),
    output:
        "results/provenance.json",
    log:
        "logs/provenance.log",
    # A tiny aggregation step: on a cluster it runs on the submitting node, no queue wait.
    localrule: True
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        depends=provenance_map(),
        # The study's settings do not enter any result the provenance covers; the figures'
        # options and the forest's reference grain as used, their defaults filled in or derived.
        config={
            **{key: value for key, value in config.items() if key != "study"},
            **FLAGS,
            "figures": FIGURE_CONTEXT.all_options(),
            "forest": {
                **config["forest"],
                "reference_grain_diameter_mm": FOREST_REFERENCE_GRAIN_MM,
            },
        },
        code=workflow_code(),
    script:
        "../scripts/provenance.py"
