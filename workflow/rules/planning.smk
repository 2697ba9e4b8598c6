# Stage "planning": the experiment planner's scenarios (planning.scenarios in the config), each
# results/planning/<scenario>.{json,csv,pdf}. A separate target, never part of the default build
# (its checked answer fits hundreds of replicates by maximum likelihood, minutes):
#     snakemake planning --cores 2
# One job per chunk of checked replicates (planning.chunk_size), then one job for the plan.
# A config without scenarios gets one, "data", that the plan job derives from the fits and
# points of the datasets (the fast answer only).
localrules:
    planning,


rule planning:
    input:
        expand(
            "results/planning/{scenario}.{ext}",
            scenario=sorted(PLANNING_SCENARIOS),
            ext=["json", "csv", "pdf"],
        ),


rule planning_check:
    input:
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
        scenario=lambda w: PLANNING_SCENARIOS[w.scenario],
        replicates=lambda w: planning_checks(w.scenario)[(int(w.runs), int(w.chunk))],
        seed=PLANNING["seed"],
    script:
        "../scripts/planning_check.py"


rule plan:
    input:
        unpack(planning_data),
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
        scenario=lambda w: PLANNING_SCENARIOS[w.scenario],
        seed=PLANNING["seed"],
    script:
        "../scripts/planning.py"
