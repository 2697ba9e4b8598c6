# The speed/accuracy study: each uncertainty method scored on seeded virtual-bench replicates of
# known truth, and the joint fit against the two-stage procedure.  A separate target, never part
# of the default build:
#     snakemake study --cores 2 --forcerun study_chunk
# (--forcerun: the committed results/benchmarks/ files are otherwise up to date).  Size it with
#     --config study='{n_replicates: 10000}'
# One job per chunk of replicates of one (method, setting); chunks hold
# max(chunk_size, n_replicates / max_chunks) replicates, so a large study stays a few hundred jobs.
import math
import sys

from fakirplane.errors import InputError

from fakirplane.study import SETTING_OPTION, study_config, study_plan


def load_study_plan():
    try:
        return study_plan(STUDY)
    except InputError as error:
        print(error.render(), file=sys.stderr)
        sys.exit(1)


STUDY = study_config(config.get("study", {}))
STUDY_PLAN = load_study_plan()
STUDY_ENTRIES = {(e["method"], e["setting_wildcard"]): e for e in STUDY_PLAN}
# Rough cost of one replicate (9 datasets) in seconds on one core, for the runtime resource.
STUDY_SECONDS = {"covariance": 2.0, "profile": 4.0}


def study_chunk_files():
    return [
        f"results/study/{e['method']}/{e['setting_wildcard']}/chunk{i:04d}.csv"
        for e in STUDY_PLAN
        for i in range(len(e["chunks"]))
    ]


def study_entry(wildcards):
    return STUDY_ENTRIES[(wildcards.method, wildcards.setting)]


def study_replicates(wildcards):
    return list(study_entry(wildcards)["chunks"][int(wildcards.chunk)])


def study_runtime(wildcards):
    """Minutes: three times the expected cost of the chunk, plus a margin."""
    entry = study_entry(wildcards)
    per = STUDY_SECONDS.get(entry["method"], 0.07 * (entry["setting"] or 1000))
    return 5 + math.ceil(3 * per * len(study_replicates(wildcards)) / 60)


def uncertainty_default():
    """The pipeline's configured method and setting: the row marked default."""
    u = config.get("uncertainty", {})
    method = u.get("method", "covariance")
    setting = {"bootstrap": u.get("n_boot"), "emcee": u.get("emcee_steps")}.get(method)
    return method, setting


rule study:
    input:
        "results/benchmarks/speed_accuracy.csv",
        "results/benchmarks/joint_vs_two_stage.csv",
        "results/benchmarks/speed_accuracy.pdf",
        "results/benchmarks/speed_accuracy.png",


rule study_chunk:
    input:
        calibration=STUDY["calibration"],
    output:
        "results/study/{method}/{setting}/chunk{chunk}.csv",
    log:
        "logs/study/{method}/{setting}/chunk{chunk}.log",
    wildcard_constraints:
        method="|".join(SETTING_OPTION),
        setting=r"none|\d+",
        chunk=r"\d+",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=study_runtime,
    params:
        replicates=study_replicates,
        seed=STUDY["seed"],
        setting=lambda wildcards: study_entry(wildcards)["setting"],
        joint=lambda wildcards: study_entry(wildcards)["joint"],
    script:
        "../scripts/study.py"


rule study_gather:
    input:
        chunks=study_chunk_files(),
    output:
        table="results/benchmarks/speed_accuracy.csv",
        joint="results/benchmarks/joint_vs_two_stage.csv",
        pdf="results/benchmarks/speed_accuracy.pdf",
        png="results/benchmarks/speed_accuracy.png",
        figure_data="results/benchmarks/speed_accuracy_figure.csv",
    log:
        "logs/study/gather.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        default=uncertainty_default(),
    script:
        "../scripts/study.py"
