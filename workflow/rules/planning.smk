# Stage "planning": the experiment planner's scenarios (planning.scenarios in the config), each
# results/planning/<scenario>.{json,csv,pdf}. A separate target, never part of the default build
# (its checked answer fits hundreds of replicates by maximum likelihood, minutes):
#     snakemake planning --cores 2
# One job per chunk of checked replicates (planning.chunk_size), then one job for the plan.
# A config without scenarios gets one, "data", derived from the fits and points of the
# datasets by a checkpoint: its runs per dataset, which name its chunks of checked replicates
# (planning.data_check_replicates), are known only once the fits are.
localrules:
    planning,


checkpoint planning_scenario:
    input:
        code=code("planning_scenario"),
        fits="results/tables/fits.csv",
        points=series_files(sorted(CATALOG.series), "points.csv"),
    output:
        DERIVED_SCENARIO_FILE,
    log:
        "logs/planning/scenarios/data.log",
    localrule: True
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        check_replicates=PLANNING["data_check_replicates"],
    script:
        "../scripts/planning_scenario.py"


rule planning:
    input:
        expand(
            "results/planning/{scenario}.{ext}",
            scenario=sorted(PLANNING_SCENARIOS),
            ext=["json", "csv", "pdf"],
        ),


rule planning_check:
    input:
        unpack(planning_derived),
        code=code("planning_check"),
        joint="results/priors.json",
    output:
        "results/planning/checks/{scenario}/runs{runs}/chunk{chunk}.csv",
    log:
        "logs/planning/{scenario}/runs{runs}/chunk{chunk}.log",
    benchmark:
        "logs/benchmarks/planning/{scenario}/runs{runs}/chunk{chunk}.tsv"
    wildcard_constraints:
        scenario=PLANNING_NAMES,
        runs=r"\d+",
        chunk=r"\d+",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=planning_chunk_minutes,
    params:
        scenario=lambda w: planning_scenario(w.scenario),
        where=planning_source,
        replicates=lambda w: planning_checks(w.scenario)[(int(w.runs), int(w.chunk))],
        seed=PLANNING["seed"],
    script:
        "../scripts/planning_check.py"


rule plan:
    input:
        unpack(planning_derived),
        code=code("planning"),
        joint="results/priors.json",
        checks=planning_check_files,
    output:
        json="results/planning/{scenario}.json",
        csv="results/planning/{scenario}.csv",
        pdf="results/planning/{scenario}.pdf",
    log:
        "logs/planning/{scenario}.log",
    wildcard_constraints:
        scenario=PLANNING_NAMES,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        scenario=lambda w: planning_scenario(w.scenario),
        where=planning_source,
        seed=PLANNING["seed"],
    script:
        "../scripts/planning.py"
