"""The speed/accuracy study: one chunk of replicates (rule study_chunk), or the gathered tables
and figure (rule study_gather)."""

import logging

import pandas as pd
import yaml

from fakirplane import contracts
from fakirplane.errors import InputError, Problem
from fakirplane.io.files import read_table, save_figure, write_table
from fakirplane.io.script import run_script
from fakirplane.io.yamlsafe import yaml_syntax_problem
from fakirplane.report.study_figure import write_speed_accuracy_figure
from fakirplane.resources import safe_load
from fakirplane.study.estimators import run_estimator_chunk, score_estimators
from fakirplane.study.replicates import run_chunk
from fakirplane.study.score import joint_vs_two_stage, score

log = logging.getLogger("fakirplane")


def read_calibration(path):
    try:
        with open(path, encoding="utf-8") as handle:
            return safe_load(handle.read())
    except OSError as error:
        raise InputError([Problem(str(path), f"cannot read the calibration: {error}")]) from None
    except yaml.YAMLError as error:
        what = "the calibration is not valid YAML"
        raise InputError([yaml_syntax_problem(str(path), error, what=what)]) from None


def write_records(path, records):
    for message in sorted(set(records["error"]) - {""}):
        log.warning("failed replicate: %s", message)
    write_table(path, records, contracts.STUDY_RECORDS)


def read_records(paths):
    records = pd.concat([read_table(f, contracts.STUDY_RECORDS) for f in paths], ignore_index=True)
    records["error"] = records["error"].fillna("").astype(str)
    return records


def chunk(snakemake):
    calibration = read_calibration(snakemake.input.calibration)
    w, p = snakemake.wildcards, snakemake.params
    log.info("%s %s: replicates %s", w.method, w.setting, p.replicates)
    records = run_chunk(
        calibration, p.replicates, p.seed, w.method, setting=p.setting, joint=p.joint
    )
    write_records(snakemake.output[0], records)


def gather(snakemake):
    records = read_records(snakemake.input.chunks)
    records["curve"] = records["curve"].fillna("").astype(str)
    method, setting = snakemake.params.default
    table = score(records, method, setting)
    joint = joint_vs_two_stage(records)
    out = snakemake.output
    write_table(out.table, table, contracts.SPEED_ACCURACY)
    write_table(out.joint, joint, contracts.JOINT_VS_TWO_STAGE)
    # Drawn from the table as written, as a redraw from the committed table draws it
    # (benchmarks/speed_accuracy.py --redraw).
    write_speed_accuracy_figure(out.table, out.pdf, out.png, out.figure_data)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        log.info("%s\n\n%s", table.to_string(index=False), joint.to_string(index=False))


def estimators_chunk(snakemake):
    calibration = read_calibration(snakemake.input.calibration)
    p = snakemake.params
    log.info("design %s: replicates %s", p.design["name"], p.replicates)
    log.info("reported fits' options: %s", p.fit)
    records = run_estimator_chunk(calibration, p.design, p.replicates, p.seed, p.method, p.fit)
    write_records(snakemake.output[0], records)


def estimators_gather(snakemake):
    table = score_estimators(read_records(snakemake.input.chunks))
    write_table(snakemake.output[0], table, contracts.COLLAPSE_ESTIMATORS)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        log.info("%s", table.to_string(index=False))


def detection_condition(snakemake):
    from fakirplane.study import detection

    name = snakemake.wildcards.condition
    runs = detection.bench_runs(snakemake.input.calibration)
    log.info("%s: %d datasets, the event tables' fits first", name, len(runs))
    fit = snakemake.params.fit
    reference = detection.reported_fits(detection.event_table_datasets(runs), fit=fit)
    row = detection.condition_row(name, snakemake.params.condition, runs, reference, fit=fit)
    write_table(snakemake.output[0], detection.trade_table([row]), contracts.DETECTION_TRADE)


def detection_gather(snakemake):
    from fakirplane.report.study_figure import detection_trade_figure
    from fakirplane.study import detection

    rows = [read_table(p, contracts.DETECTION_TRADE) for p in snakemake.input.rows]
    table = pd.concat(rows, ignore_index=True)
    out = snakemake.output
    write_table(
        out.table, detection.trade_table(table.to_dict("records")), contracts.DETECTION_TRADE
    )
    save_figure(detection_trade_figure(table), out.pdf, out.png)
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        log.info("%s", table.to_string(index=False))


STEPS = {
    "detection_condition": detection_condition,
    "detection_gather": detection_gather,
    "study_chunk": chunk,
    "study_gather": gather,
    "estimators_chunk": estimators_chunk,
    "estimators_gather": estimators_gather,
}


def main(snakemake):
    STEPS[snakemake.rule](snakemake)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
