"""What the fork server of tests/snakemake_process.py does once, before it forks any run:
import Snakemake, its plugins and the libraries they import, and collect the plugin registries.

A registry collects its plugins on first use by scanning every module on sys.path; a forked run
finds them collected. On a dry run of the bundled build that saves 0.13 s of CPU, and the imports
of what every run imports besides another 0.09 (0.83 -> 0.61 s, medians of 5). Only third-party
code is imported here: the fakirplane package of each run is imported by the run itself, from its
own copy.
"""

import importlib

from snakemake_interface_executor_plugins.registry import ExecutorPluginRegistry
from snakemake_interface_logger_plugins.registry import LoggerPluginRegistry
from snakemake_interface_report_plugins.registry import ReportPluginRegistry
from snakemake_interface_scheduler_plugins.registry import SchedulerPluginRegistry
from snakemake_interface_storage_plugins.registry import StoragePluginRegistry

MODULES = (
    "snakemake.cli",
    "snakemake.api",
    "snakemake.scheduling.job_scheduler",
    "snakemake.persistence",
    "snakemake_executor_plugin_slurm",
    # ...and what every run imports besides, on its way to the DAG
    "requests",
    "smart_open",
    "nbformat",
    "platformdirs",
    "argparse_dataclass",
    "pandas",
    "numpy",
    "yaml",
    "jsonschema",
)

for name in MODULES:
    importlib.import_module(name)
for registry in (
    ExecutorPluginRegistry,
    LoggerPluginRegistry,
    ReportPluginRegistry,
    SchedulerPluginRegistry,
    StoragePluginRegistry,
):
    registry()  # a singleton: later calls return it, collected
