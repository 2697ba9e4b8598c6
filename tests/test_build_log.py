"""The build's terminal output (`make paper`: snakemake --logger fakirplane): one line per job
with the step counter, Snakemake's own messages for errors, warnings and dry runs."""

from __future__ import annotations

import io
import logging
from dataclasses import dataclass

from snakemake_interface_logger_plugins.common import LogEvent

from snakemake_logger_plugin_fakirplane import LogHandler, job_counts, job_label


@dataclass
class Settings:
    printshellcmds: bool = False
    nocolor: bool = True
    quiet: tuple = ()
    debug_dag: bool = False
    verbose: bool = False
    show_failed_logs: bool = False
    stdout: bool = True
    dryrun: bool = False


def record(msg, level=logging.INFO, **extra) -> logging.LogRecord:
    rec = logging.LogRecord("snakemake", level, __file__, 1, msg, None, None)
    rec.__dict__.update(extra)
    return rec


JOB = {
    "jobid": 3,
    "rule_msg": None,
    "rule_name": "fits",
    "local": True,
    "is_checkpoint": False,
    "input": ["raw_data/dg0.2_bottom/dataset.yaml", "src/fakirplane/science/fits.py"],
    "output": ["results/series/dg0.2/fits.json"],
    "log": ["logs/series/dg0.2.log"],
    "benchmark": None,
    "reason": "Missing output files",
    "wildcards": {"series": "dg0.2"},
    "priority": 0,
    "threads": 1,
    "resources": {},
    "indent": False,
}


def printed(records, **settings) -> list[str]:
    handler = LogHandler(Settings(**settings), None)
    out = io.StringIO()
    handler.stream = out
    for rec in records:
        handler.emit(rec)
    return out.getvalue().splitlines()


def a_job_run():
    return [
        record("Building DAG of jobs..."),
        record("Job stats: ...", event=LogEvent.RUN_INFO, stats={"fits": 1, "total": 1}),
        record("Select jobs to execute..."),
        record("Execute 1 jobs...", event=LogEvent.JOB_STARTED, jobs=[3]),
        record("rule fits", event=LogEvent.JOB_INFO, **JOB),
        record("Finished jobid: 3", event=LogEvent.JOB_FINISHED, job_id=3),
        record(None, event=LogEvent.PROGRESS, done=1, total=1),
        record("Complete log(s): /x/.snakemake/log/a.log"),
    ]


def test_a_run_is_the_job_counts_one_line_per_job_and_the_log_file():
    assert printed(a_job_run()) == [
        "1 jobs: fits 1",
        "1 of 1 steps (100%) done: fits series=dg0.2",
        "Complete log(s): /x/.snakemake/log/a.log",
    ]


def test_errors_warnings_and_dry_runs_are_printed_as_snakemake_prints_them():
    error = {k: JOB[k] for k in ("rule_name", "jobid", "input", "output", "log")}
    error |= {"rule_msg": None, "conda_env": None, "shellcmd": None, "aux": {}}
    lines = printed(
        [
            record(None, logging.ERROR, event=LogEvent.JOB_ERROR, **error),
            record("the ends of 2 runs are missing", logging.WARNING),
        ]
    )
    text = "\n".join(lines)
    assert "Error in rule fits:" in text and "src/fakirplane/science/fits.py" in text
    assert "the ends of 2 runs are missing" in text
    dry = "\n".join(printed(a_job_run(), dryrun=True))
    assert "rule fits:" in dry and "input: raw_data/dg0.2_bottom/dataset.yaml" in dry
    assert "Building DAG of jobs..." in dry


def test_labels_and_counts():
    assert job_label("collapse", {}) == "collapse"
    assert job_label("figure", {"figure": "fig4"}) == "figure figure=fig4"
    assert job_counts({"figure": 9, "fits": 7, "total": 16}) == "16 jobs: figure 9, fits 7"
