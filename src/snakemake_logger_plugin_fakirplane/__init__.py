"""A Snakemake logger that prints one line per finished job: ``snakemake --logger fakirplane``.

Snakemake's own terminal output gives every job a block listing all its inputs; a job's inputs
include every library file its script imports (workflow/rules/common.smk, ``code``), so a build
of the paper printed about 400 lines and its step counter was lost between them. This handler
prints instead the job counts once and then, per job, the step counter with the job's rule and
wildcards ("3 of 23 steps (13%) done: fits series=dg0.2"). Warnings, errors (with Snakemake's
full job block, inputs included) and every other message are printed as Snakemake prints them,
and the complete log is still written to .snakemake/log/. A dry run is printed as Snakemake
prints it. ``make paper`` uses it.

Snakemake finds it by its module name (prefix ``snakemake_logger_plugin_``) and imports it at
every start, whichever logger is asked for: it imports nothing of fakirplane's and nothing heavy.
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass

from snakemake_interface_logger_plugins.base import LogHandlerBase
from snakemake_interface_logger_plugins.common import LogEvent
from snakemake_interface_logger_plugins.settings import LogHandlerSettingsBase

# Messages of the scheduler and the set-up that say nothing a reader of a build needs.
SILENT_EVENTS = {
    LogEvent.WORKFLOW_STARTED,
    LogEvent.JOB_STARTED,
    LogEvent.JOB_FINISHED,
    LogEvent.RESOURCES_INFO,
    LogEvent.SHELLCMD,
}
SILENT_PREFIXES = (
    "Select jobs to execute",
    "Using shell:",
    "Assuming unrestricted shared filesystem usage",
    "Building DAG of jobs",
    "DAG of jobs will be updated after completion",
    "Updating checkpoint dependencies",
)


@dataclass
class LogHandlerSettings(LogHandlerSettingsBase):
    """No settings: the handler has none."""


def job_label(rule: str, wildcards: dict | None) -> str:
    """A job as one short phrase: its rule and wildcards, e.g. 'fits series=dg0.2'."""
    pairs = " ".join(f"{k}={v}" for k, v in (wildcards or {}).items())
    return f"{rule} {pairs}".strip()


def job_counts(stats: dict | None) -> str:
    """Snakemake's job-count table in one line: '23 jobs: figure 9, fits 7, ...'."""
    counts = {k: v for k, v in (stats or {}).items() if k != "total"}
    total = (stats or {}).get("total", sum(counts.values()))
    return f"{total} jobs: " + ", ".join(f"{rule} {n}" for rule, n in counts.items())


class LogHandler(LogHandlerBase):
    """Writes to stderr: compact job lines, everything else as Snakemake formats it."""

    def __post_init__(self) -> None:
        from snakemake.logging import DefaultFilter, DefaultFormatter

        s = self.common_settings
        self.default_filter = DefaultFilter(
            s.quiet, s.debug_dag, s.verbose, s.dryrun, s.printshellcmds
        )
        self.setFormatter(DefaultFormatter(s.quiet, s.show_failed_logs))
        self.stream = sys.stdout if s.stdout else sys.stderr
        self.jobs: dict[int, str] = {}  # job id -> label, from the job's announcement
        self.finished: list[str] = []  # labels of jobs finished and not yet counted

    def compact(self, record: logging.LogRecord) -> str | None:
        """The line a record becomes ('' for none), or None to print it as Snakemake does."""
        event = getattr(record, "event", None)
        if event == LogEvent.JOB_INFO:
            self.jobs[record.jobid] = job_label(record.rule_name, record.wildcards)
            return ""
        if event == LogEvent.JOB_FINISHED:
            self.finished.append(self.jobs.get(record.job_id, f"job {record.job_id}"))
            return ""
        if event == LogEvent.PROGRESS:
            done, total = record.done, record.total
            line = f"{done} of {total} steps ({100 * done / max(total, 1):.0f}%) done"
            labels, self.finished = self.finished, []
            return f"{line}: {', '.join(labels)}" if labels else line
        if event == LogEvent.RUN_INFO and isinstance(getattr(record, "stats", None), dict):
            return job_counts(record.stats)
        if event in SILENT_EVENTS:
            return ""
        if record.levelno == logging.INFO and str(record.msg).startswith(SILENT_PREFIXES):
            return ""
        return None

    def emit(self, record: logging.LogRecord) -> None:
        try:
            if not self.default_filter.filter(record):
                return
            text = None if self.common_settings.dryrun else self.compact(record)
            if text is None:
                text = self.format(record)
            if text:
                self.stream.write(text + "\n")
                self.stream.flush()
        except Exception:
            self.handleError(record)

    @property
    def writes_to_stream(self) -> bool:
        return True

    @property
    def writes_to_file(self) -> bool:
        return False

    @property
    def has_filter(self) -> bool:
        return True

    @property
    def has_formatter(self) -> bool:
        return True

    @property
    def needs_rulegraph(self) -> bool:
        return False
