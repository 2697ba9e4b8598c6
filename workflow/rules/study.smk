# The speed/accuracy study: each uncertainty method scored on seeded virtual-bench replicates of
# known truth, and the joint fit against the two-stage procedure.  A separate target, never part
# of the default build:
#     snakemake study --cores 2 --forcerun study_chunk
# (--forcerun: the committed results/benchmarks/ files are otherwise up to date).  Size it with
#     --config study='{n_replicates: 10000}'
# One job per chunk of replicates of one (method, setting); chunks hold
# max(chunk_size, n_replicates / max_chunks) replicates, so a large study stays a few hundred jobs.
# The helpers live in fakirplane.study.plan (study_plan, chunk_paths, chunk_runtime_minutes).
from fakirplane.study import plan as study_mod
from fakirplane.study import detection as study_detection

# The bench calibration: the configured file, else the workflow's own (config/bench/paper.yaml).
_study_config = dict(config.get("study", {}))
_study_config["calibration"] = user_or_workflow_file(
    _study_config.get("calibration"), "config/bench/paper.yaml"
)
STUDY = study_mod.study_config(_study_config)
STUDY_PLAN = or_stop(lambda: study_mod.study_plan(STUDY))
STUDY_ENTRIES = {(e["method"], e["setting_wildcard"]): e for e in STUDY_PLAN}
ESTIMATOR_PLAN = or_stop(lambda: study_mod.estimator_plan(STUDY))
ESTIMATOR_CASES = ESTIMATOR_PLAN["cases"]


rule study:
    input:
        "results/benchmarks/speed_accuracy.csv",
        "results/benchmarks/joint_vs_two_stage.csv",
        "results/benchmarks/speed_accuracy.pdf",
        "results/benchmarks/speed_accuracy.png",
        "results/benchmarks/collapse_estimators.csv",
        "results/benchmarks/detection_trade.csv",
        "results/benchmarks/detection_trade.pdf",
        "results/benchmarks/detection_trade.png",
    # Light: on a cluster it runs on the submitting node.
    localrule: True


rule study_chunk:
    input:
        calibration=STUDY["calibration"],
        code=code("study"),
    output:
        "results/study/{method}/{setting}/chunk{chunk}.csv",
    log:
        "logs/study/{method}/{setting}/chunk{chunk}.log",
    benchmark:
        "logs/benchmarks/study/{method}/{setting}/chunk{chunk}.tsv"
    wildcard_constraints:
        method="|".join(study_mod.SETTING_OPTION),
        setting=r"none|\d+",
        chunk=r"\d+",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=lambda w: study_mod.chunk_runtime_minutes(
            STUDY_ENTRIES[(w.method, w.setting)], int(w.chunk)
        ),
    params:
        replicates=lambda w: list(
            STUDY_ENTRIES[(w.method, w.setting)]["chunks"][int(w.chunk)]
        ),
        seed=STUDY["seed"],
        setting=lambda w: STUDY_ENTRIES[(w.method, w.setting)]["setting"],
        joint=lambda w: STUDY_ENTRIES[(w.method, w.setting)]["joint"],
    script:
        "../scripts/study.py"


rule study_gather:
    input:
        chunks=study_mod.chunk_paths(STUDY_PLAN),
        code=code("study"),
    output:
        table="results/benchmarks/speed_accuracy.csv",
        joint="results/benchmarks/joint_vs_two_stage.csv",
        pdf="results/benchmarks/speed_accuracy.pdf",
        png="results/benchmarks/speed_accuracy.png",
        figure_data="results/benchmarks/speed_accuracy_figure.csv",
    log:
        "logs/study/gather.log",
    # Light: on a cluster it runs on the submitting node.
    localrule: True
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        default=study_mod.default_method(config.get("uncertainty")),
    script:
        "../scripts/study.py"


# The estimators of every reported number on replicates of each design (study.designs).
rule estimators_chunk:
    input:
        calibration=STUDY["calibration"],
        code=code("study"),
    output:
        "results/study/estimators/{design}/chunk{chunk}.csv",
    log:
        "logs/study/estimators/{design}/chunk{chunk}.log",
    benchmark:
        "logs/benchmarks/study/estimators/{design}/chunk{chunk}.tsv"
    wildcard_constraints:
        design="|".join(map(re.escape, ESTIMATOR_CASES)),
        chunk=r"\d+",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=lambda w: 2
        + len(ESTIMATOR_CASES[w.design]["chunks"][int(w.chunk)]) // 4,
    params:
        replicates=lambda w: list(ESTIMATOR_CASES[w.design]["chunks"][int(w.chunk)]),
        design=lambda w: ESTIMATOR_CASES[w.design]["design"],
        seed=STUDY["seed"],
        method=ESTIMATOR_PLAN["method"],
        # the reported fits' config (fits.smk's params): the study scores what the build reports
        fit=study_mod.reported_fit_options(config),
    script:
        "../scripts/study.py"


rule estimators_gather:
    input:
        chunks=[
            f"results/study/estimators/{name}/chunk{i}.csv"
            for name, case in ESTIMATOR_CASES.items()
            for i in range(len(case["chunks"]))
        ],
        code=code("study"),
    output:
        "results/benchmarks/collapse_estimators.csv",
    log:
        "logs/study/estimators_gather.log",
    # Light: on a cluster it runs on the submitting node.
    localrule: True
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    script:
        "../scripts/study.py"


# The trace detector's trade (study.detection): one job per condition, each recording the
# calibration's runs as traces, detecting, scoring and fitting them beside the event tables.
TRACE_CONDITIONS = or_stop(lambda: study_detection.trace_conditions(STUDY["traces"]))


rule detection_condition:
    input:
        calibration=STUDY["calibration"],
        code=code("study"),
    output:
        "results/study/detection/{condition}.csv",
    log:
        "logs/study/detection/{condition}.log",
    benchmark:
        "logs/benchmarks/study/detection/{condition}.tsv"
    wildcard_constraints:
        condition="|".join(map(re.escape, TRACE_CONDITIONS)),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        condition=lambda w: TRACE_CONDITIONS[w.condition],
        fit=study_mod.reported_fit_options(config),
    script:
        "../scripts/study.py"


rule detection_gather:
    input:
        rows=expand(
            "results/study/detection/{condition}.csv", condition=TRACE_CONDITIONS
        ),
        code=code("study"),
    output:
        table="results/benchmarks/detection_trade.csv",
        pdf="results/benchmarks/detection_trade.pdf",
        png="results/benchmarks/detection_trade.png",
    log:
        "logs/study/detection_gather.log",
    # Light: on a cluster it runs on the submitting node.
    localrule: True
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/study.py"
