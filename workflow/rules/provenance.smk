# Stage "provenance": every figure and table mapped to the SHA-256 of the raw files behind it,
# the config values used and the code version.


def raw_files_of(groups):
    return [str(p) for g in groups for d in CATALOG.groups[g] for p in raw_files(d)]


def raw_files(dataset):
    return [RAW / dataset / METADATA_FILE, RAW / dataset / EVENTS_FILE]


def provenance_map():
    """Each result and the raw files it is computed from (fixed by the job graph)."""
    everything = raw_files_of(GROUPS)
    depends = {
        "results/figures/fig1.csv": [],
        "results/figures/fig2.csv": raw_files_of(fig2_groups()),
        "results/figures/fig3.csv": raw_files_of(CATALOG.bottom_groups()),
        "results/figures/fig4.csv": raw_files_of(fig4_groups()),
    }
    for name in ["fig5", "fig6", "fig7", "fig8"]:
        depends[f"results/figures/{name}.csv"] = everything
    for table in [
        "results/tables/fits.csv",
        "results/collapse.json",
        "results/tables/critical_height.csv",
        "results/validation.csv",
    ]:
        depends[table] = everything
    return depends


rule provenance:
    input:
        raw=raw_files_of(GROUPS),
        results=list(provenance_map()),
    output:
        "results/provenance.json",
    log:
        "logs/provenance.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        depends=provenance_map(),
        config=config,
        code=["src/fakirplane", "workflow", "Snakefile"],
    script:
        "../scripts/provenance.py"
