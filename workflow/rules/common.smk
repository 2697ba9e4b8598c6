# Dataset discovery and the helpers that turn wildcards into input lists.
#
# Paths: the config's paths and every output are relative to the working directory of the run
# (a clone, or a project of one's own importing this workflow as a module); the workflow's own
# files (scripts, the manuscript template, the paper's numbers) are found with
# workflow.source_path, which also fetches them when the module comes from github(...).
import functools
import os
import re
import sys
import threading
from pathlib import Path

from fakirplane.domain import EVENTS_FILE, METADATA_FILE, compares_with_paper
from fakirplane.io.files import read_json
from fakirplane.io.logs import discover
from fakirplane.codedeps import modules_of
from fakirplane.study.plan import chunks as replicate_chunks
from fakirplane.study.design_from_data import DERIVED_SCENARIO, DERIVED_SOURCE
from fakirplane.report import figures as figure_registry
from fakirplane.errors import InputError


def as_flag(value):
    """--config key=false arrives as the string 'false'."""
    if isinstance(value, str):
        return value.lower() in ("true", "yes")
    return bool(value)


# The yes/no switches as booleans (config itself is left as given).
FLAGS = {
    key: as_flag(config[key]) for key in ("validate", "manuscript", "pool_duplicates")
}

RAW = Path(config["raw_data"])


def or_stop(build):
    """build(); bad raw data or settings are one readable block, without a traceback."""
    try:
        return build()
    except InputError as error:
        print(error.render(), file=sys.stderr)
        sys.exit(1)


def load_catalog():
    """Discover the datasets."""
    selection = {key: config.get(key, []) for key in ("include", "exclude")}
    return discover(RAW, **selection, pool_duplicates=FLAGS["pool_duplicates"])


def figure_context():
    """What the figures' declarations read their inputs and settings from, its figure options
    checked."""
    context = figure_registry.Context(config, CATALOG)
    context.check_options()
    return context


CATALOG = or_stop(load_catalog)
DATASETS = sorted(CATALOG.entries)
GROUPS = sorted(CATALOG.groups)
SERIES = sorted(CATALOG.series)
FIGURE_CONTEXT = or_stop(figure_context)
FIGURES = list(figure_registry.MODULES)
PAPER_FIGURES = figure_registry.paper_figures()


wildcard_constraints:
    series="|".join(map(re.escape, SERIES)),
    dataset="|".join(map(re.escape, DATASETS)),
    figure="|".join(map(re.escape, FIGURES)),


def detected_file(name, series="{series}", dataset="{dataset}"):
    """A file of the detect stage: results/series/<series>/detected/<dataset>/<name>."""
    return f"results/series/{series}/detected/{dataset}/{name}"


def events_file(dataset):
    """A dataset's event table: its avalanches.csv, or the one detected from its traces."""
    entry = CATALOG.entries[dataset]
    if entry.from_traces:
        series = CATALOG.series_of(CATALOG.group_of(dataset))
        return detected_file("avalanches.csv", series, dataset)
    return RAW / dataset / EVENTS_FILE


def series_raw_inputs(wildcards):
    """The metadata and the event table of every dataset of one series, and the detection QC
    of those given as traces (none when every dataset is an event table)."""
    datasets = CATALOG.series_datasets(wildcards.series)
    return {
        "metadata": [RAW / d / METADATA_FILE for d in datasets],
        "events": [events_file(d) for d in datasets],
        "detection_qc": [
            detected_file("detection_qc.json", wildcards.series, d)
            for d in datasets
            if CATALOG.entries[d].from_traces
        ],
    }


def trace_raw_inputs(wildcards):
    """The raw files of one dataset given as traces: dataset.yaml, runs.csv, the traces."""
    metadata, runs, *traces = CATALOG.entries[wildcards.dataset].raw_files()
    return {"metadata": metadata, "runs_table": runs, "traces": traces}


TRACE_DATASETS = [d for d in DATASETS if CATALOG.entries[d].from_traces]
TRACE_FIGURES = [
    f"results/figures/traces/{CATALOG.series_of(CATALOG.group_of(d))}/{d}.png"
    for d in TRACE_DATASETS
]


def series_groups(wildcards):
    """The fit groups of one series, bottom first, as the catalog resolved them."""
    return CATALOG.series_groups(wildcards.series)


series_files = figure_registry.series_files


def forest_scenarios():
    return sorted(config["forest"]["scenarios"])


FOREST_REFERENCE_GRAIN_MM = FIGURE_CONTEXT.forest_reference_grain_mm()


def forest_reference_series():
    return FIGURE_CONTEXT.forest_reference_series()


def forest_scenario(wildcards):
    """One scenario's settings from config (forest.scenarios.<name>)."""
    return config["forest"]["scenarios"][wildcards.scenario]


# The experiment planner's scenarios (planning.smk): each one's chunks of checked replicates.

PLANNING = config["planning"]
# A config without scenarios plans the datasets' own design: the checkpoint planning_scenario
# derives it from the fits and points (study.design_from_data), so its scenario here is None.
PLANNING_SCENARIOS = PLANNING.get("scenarios") or {DERIVED_SCENARIO: None}
PLANNING_NAMES = "|".join(map(re.escape, PLANNING_SCENARIOS)) or "no-scenario"
DERIVED_SCENARIO_FILE = f"results/planning/scenarios/{DERIVED_SCENARIO}.json"


def planning_scenario(scenario):
    """The scenario's keys: the config's, or, for the derived one, those its checkpoint read
    from the data (Snakemake plans the jobs that need them once it has run)."""
    s = PLANNING_SCENARIOS[scenario]
    if s is not None:
        return s
    return read_json(checkpoints.planning_scenario.get().output[0])


def planning_source(wildcards):
    """Where the scenario came from, as its plan says it."""
    if PLANNING_SCENARIOS[wildcards.scenario] is None:
        return DERIVED_SOURCE
    return f"config.yaml (planning.scenarios.{wildcards.scenario})"


def planning_checks(scenario):
    """{(runs per dataset, chunk index): replicates} of one scenario's checked answer."""
    s = planning_scenario(scenario)
    runs = s.get("check_runs") or [s["runs_per_dataset"]]
    split = replicate_chunks(
        int(s.get("check_replicates", 0)), int(PLANNING["chunk_size"])
    )
    return {(int(r), i): list(c) for r in runs for i, c in enumerate(split)}


def planning_check_files(wildcards):
    return [
        f"results/planning/checks/{wildcards.scenario}/runs{runs}/chunk{i}.csv"
        for runs, i in planning_checks(wildcards.scenario)
    ]


def planning_derived(wildcards):
    """The derived scenario's file, for its check and plan jobs; none for a scenario of the
    config."""
    if PLANNING_SCENARIOS[wildcards.scenario] is not None:
        return {}
    return {"scenario": DERIVED_SCENARIO_FILE}


def planning_chunk_minutes(wildcards):
    """About a second per dataset and replicate, doubled for a loaded node."""
    s = planning_scenario(wildcards.scenario)
    n = len(
        planning_checks(wildcards.scenario)[(int(wildcards.runs), int(wildcards.chunk))]
    )
    datasets = len(s["grain_diameters_mm"]) * (1 + len(s.get("planes") or []))
    return 2 + (2 * n * datasets * int(wildcards.runs)) // (16 * 60)


# Figures: each one's inputs and settings come from its declaration (report.figures).


def figure_inputs(wildcards):
    return {
        **figure_registry.figure(wildcards.figure).inputs(FIGURE_CONTEXT),
        "code": code("figures", figure_registry.MODULES[wildcards.figure]),
    }


def figure_settings(wildcards):
    return figure_registry.figure(wildcards.figure).settings(FIGURE_CONTEXT)


def figure_caption(wildcards):
    return figure_registry.caption_of(wildcards.figure, FIGURE_CONTEXT)


def all_targets():
    targets = [
        "results/tables/fits.csv",
        "results/tables/critical_height.csv",
        "results/tables/model_comparison.csv",
        "results/collapse.json",
        "results/priors.json",
        "results/tables/fits_two_stage.csv",
        "results/collapse_two_stage.json",
        *VALIDATION_TABLE,
        "results/provenance.json",
    ]
    targets += expand(
        "results/figures/{figure}.{ext}", figure=FIGURES, ext=["pdf", "png", "csv"]
    )
    targets += expand("results/tex/{name}.tex", name=TEX_TABLES)
    targets += expand("results/forest/{scenario}.json", scenario=forest_scenarios())
    targets += TRACE_FIGURES
    # Stated by the config alone, whatever the machine has: without TeX the manuscript job
    # stops, after everything else is built, with what to install.
    if FLAGS["manuscript"]:
        targets.append("results/manuscript/manuscript.pdf")
    return targets


def group_metadata_params(wildcards):
    """Validated metadata of a group's datasets (read once, at parse time)."""
    return {d: CATALOG.entries[d].metadata for d in CATALOG.groups[wildcards.group]}


def metadata_of_groups(groups):
    return {
        g: {d: CATALOG.entries[d].metadata for d in CATALOG.groups[g]} for g in groups
    }


def raw_files_of(groups):
    return FIGURE_CONTEXT.raw_files(d for g in groups for d in CATALOG.groups[g])


def provenance_map():
    """Each result of the default build and the raw files it is computed from: a figure's from
    its declaration's inputs (report.figures.raw_inputs), every table gathered over the series
    from all of them. Called once the stages' rules exist (provenance.smk)."""
    everything = raw_files_of(GROUPS)
    depends = {
        f"results/figures/{name}.csv": figure_registry.raw_inputs(name, FIGURE_CONTEXT)
        for name in FIGURES
    }
    gathered = [
        *rules.collapse.output,
        *VALIDATION_TABLE,
        *expand(rules.forest.output.json, scenario=forest_scenarios()),
        *expand("results/tex/{name}.tex", name=TEX_TABLES),
    ]
    for table in map(str, gathered):
        depends[table] = everything
    return depends


# workflow/rules, the folder of this file (a local path, or a github() address for a module)
RULES_DIR = workflow.current_basedir


def workflow_file(path):
    """A file of the workflow itself, by its path in the repository (e.g. "manuscript/x.tex"):
    a local path wherever the workflow lives (a clone, a local module, or Snakemake's copy of a
    module fetched with github(...)), never relative to the working directory."""
    return workflow.source_path(f"../../{path}")


def user_or_workflow_file(configured, path):
    """The configured file (relative to the working directory) or, when none is configured,
    the workflow's own file at this path of the repository."""
    return configured if configured else workflow_file(path)


# The validation file: one's own (config key "published") or the paper's numbers, named in
# messages as configured (the paper's file by its path in the repository).
PUBLISHED_NAME_PAPER = "config/published.yaml"
PUBLISHED_NAME = config.get("published") or PUBLISHED_NAME_PAPER
PUBLISHED = user_or_workflow_file(config.get("published"), PUBLISHED_NAME)


def own_validation_file():
    """Whether `published` names a validation file of one's own: any file whose bytes are not
    the workflow's config/published.yaml (the paper's numbers; a deployed project holds a copy).
    """
    given = config.get("published")
    if not given:
        return False
    paper = Path(str(workflow_file(PUBLISHED_NAME_PAPER)))
    mine = Path(given)
    return not (
        mine.is_file() and paper.is_file() and mine.read_bytes() == paper.read_bytes()
    )


# Read once a run: both files' bytes are compared.
OWN_VALIDATION_FILE = own_validation_file()

# results/validation.csv, made only where there is something to compare (domain.compares_with_paper)
VALIDATION_TABLE = (
    ["results/validation.csv"]
    if compares_with_paper(FLAGS["validate"], OWN_VALIDATION_FILE, CATALOG)
    else []
)


def validation_file_name(wildcards):
    """The validation file as messages name it (a function: the name is no input path)."""
    return PUBLISHED_NAME


def committed_study_table(name):
    """A table of the speed/accuracy study that the manuscript quotes: the run's own, when
    `snakemake study` made one here, else the one committed with the workflow (a path that does
    not exist when neither has it: the manuscript then says "not measured")."""
    path = f"results/benchmarks/{name}"
    if Path(path).is_file():
        return path
    shipped = RULES_DIR.join(f"../../{path}")
    return workflow_file(path) if workflow.sourcecache.exists(shipped) else path


def workflow_code():
    """The workflow's own code, for the provenance's digest: its folder when it is on this disk
    (a clone or a local module), else the files Snakemake fetched and parsed (github(...)).
    """
    if RULES_DIR.is_local:
        return [run_path(Path(str(RULES_DIR)).parent)]
    return [
        workflow.sourcecache.get_path(f) for f in workflow.included if not f.is_local
    ]


def code(script, *modules):
    """The library files a rule's script runs, derived from its imports (and the named modules'),
    so that editing any of them reruns exactly the jobs that run it."""
    files = modules_of([workflow_file(f"workflow/scripts/{script}.py")], modules)
    return [run_path(f) for f in files]


# The checkout this workflow runs from, when it is on this disk (None for a github() module).
CHECKOUT = Path(str(RULES_DIR)).resolve().parents[1] if RULES_DIR.is_local else None


# The working directory of the run, as run_path compares paths with it: it does not change
# while the workflow is parsed (--directory is entered before).
RUN_DIR = Path.cwd().resolve()


@functools.cache
def run_path(path):
    """A path as the rules name it: relative to the working directory when both lie in the
    workflow's checkout (a clone run from its root, or `--directory .test`: the code is then
    ../src/...), so that a copy of the tree, laid out the same, plans no job again; also
    relative inside the working directory; absolute otherwise (a project importing the workflow
    as a module, an installed package), where a relative path would name the code through the
    project's place on the disk. Cached: every rule names the same package files (about a
    thousand calls a run, each resolving its path on the disk)."""
    path = Path(path).resolve()
    in_checkout = CHECKOUT is not None and all(
        p.is_relative_to(CHECKOUT) for p in (path, RUN_DIR)
    )
    if path.is_relative_to(RUN_DIR) or in_checkout:
        return os.path.relpath(path, RUN_DIR)
    return str(path)


def release_scheduler_timers(log):
    """Let the run exit as soon as it is done.

    Snakemake's job-rate limiter re-arms a one-second threading.Timer (a non-daemon thread) at
    every scheduling step; once the scheduler has returned they wake nobody, but Python waits for
    them at exit, which added about 1.1 s to every run that executed a job (measured). Cancelling
    them here, after the last job, removes that wait and nothing else.
    """
    for thread in threading.enumerate():
        if isinstance(thread, threading.Timer):
            thread.cancel()


onsuccess:
    release_scheduler_timers(log)


onerror:
    release_scheduler_timers(log)
