"""The speed/accuracy study: one chunk of replicates (rule study_chunk), or the gathered tables
and figure (rule study_gather)."""

import logging

import pandas as pd
import yaml

from fakirplane import figures, study
from fakirplane.errors import InputError, Problem
from fakirplane.fileio import read_csv, run_script, write_csv, write_text

log = logging.getLogger("fakirplane")


def table_text(frame: pd.DataFrame) -> str:
    # Six significant digits: the Monte-Carlo error is far larger than that.
    return frame.to_csv(index=False, float_format="%.6g", lineterminator="\n")


def chunk(snakemake):
    path = snakemake.input.calibration
    try:
        with open(path, encoding="utf-8") as handle:
            calibration = yaml.safe_load(handle)
    except (OSError, yaml.YAMLError) as error:
        raise InputError([Problem(str(path), f"cannot read the calibration: {error}")]) from None
    w, p = snakemake.wildcards, snakemake.params
    log.info("%s %s: replicates %s", w.method, w.setting, p.replicates)
    records = study.run_chunk(
        calibration, p.replicates, p.seed, w.method, setting=p.setting, joint=p.joint
    )
    for message in sorted(set(records["error"]) - {""}):
        log.warning("failed replicate: %s", message)
    write_csv(snakemake.output[0], records)


def gather(snakemake):
    records = pd.concat([read_csv(f) for f in snakemake.input.chunks], ignore_index=True)
    records["error"] = records["error"].fillna("").astype(str)
    records["curve"] = records["curve"].fillna("").astype(str)
    method, setting = snakemake.params.default
    table = study.score(records, method, setting)
    joint = study.joint_vs_two_stage(records)
    out = snakemake.output
    write_text(out.table, table_text(table))
    write_text(out.joint, table_text(joint))
    # The figure labels the collapse slope under its short key.
    shown = table.replace({"parameter": {"collapse_slope": "slope"}})
    fig, data = figures.fig_speed_accuracy(shown)
    figures.save_figure(fig, out.pdf, out.png)
    figures.write_figure_data(data, out.figure_data)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        log.info("%s\n\n%s", table.to_string(index=False), joint.to_string(index=False))


def main(snakemake):
    (gather if snakemake.rule == "study_gather" else chunk)(snakemake)


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
