# Dataset discovery and the helpers that turn wildcards into input lists.
#
# Paths: the config's paths and every output are relative to the working directory of the run
# (a clone, or a project of one's own importing this workflow as a module); the workflow's own
# files (scripts, the manuscript template, the paper's numbers) are found with
# workflow.source_path, which also fetches them when the module comes from github(...).
import os
import re
import sys
import threading
from pathlib import Path

from fakirplane.domain import EVENTS_FILE, METADATA_FILE
from fakirplane.io.logs import discover
from fakirplane.codedeps import modules_of
from fakirplane.study.plan import chunks as replicate_chunks
from fakirplane.report.figures import FIGURES as FIGURE_SPECS, PAPER_FIGURES
from fakirplane.report.manuscript import INSTALL_HINT as TEX_INSTALL_HINT, tex_available
from fakirplane.errors import InputError


def as_flag(value):
    """--config key=false arrives as the string 'false'."""
    if isinstance(value, str):
        return value.lower() in ("true", "yes")
    return bool(value)


for _flag in ("validate", "manuscript", "pool_duplicates"):
    config[_flag] = as_flag(config[_flag])

RAW = Path(config["raw_data"])
FIGURES = PAPER_FIGURES


def load_catalog():
    """Discover the datasets; bad raw data is one readable block, without a traceback."""
    try:
        selection = {key: config.get(key, []) for key in ("include", "exclude")}
        return discover(
            RAW, **selection, pool_duplicates=config.get("pool_duplicates", False)
        )
    except InputError as error:
        print(error.render(), file=sys.stderr)
        sys.exit(1)


CATALOG = load_catalog()
DATASETS = sorted(CATALOG.entries)
GROUPS = sorted(CATALOG.groups)
SERIES = sorted(CATALOG.series)


wildcard_constraints:
    series="|".join(map(re.escape, SERIES)),
    figure="|".join(map(re.escape, FIGURE_SPECS)),


def raw_files(dataset):
    return [RAW / dataset / METADATA_FILE, RAW / dataset / EVENTS_FILE]


def series_raw_inputs(wildcards):
    """The raw files of every dataset of one series."""
    datasets = CATALOG.series_datasets(wildcards.series)
    return {
        "metadata": [RAW / d / METADATA_FILE for d in datasets],
        "events": [RAW / d / EVENTS_FILE for d in datasets],
    }


def series_groups(wildcards):
    """The fit groups of one series, bottom first, as the catalog resolved them."""
    return CATALOG.series_groups(wildcards.series)


def series_files(series, name):
    return [f"results/series/{s}/{name}" for s in series]


def series_with_grains(grains_mm):
    """The series of these grain sizes (each must be a grain size of the data)."""
    chosen = {
        CATALOG.series_of(g)
        for grain in grains_mm
        for g in CATALOG.groups_with_grain(float(grain))
    }
    return sorted(chosen)


def fig2_series():
    return series_with_grains(config["figures"]["fig2_grain_diameters_mm"])


def fig4_series():
    return series_with_grains([config["figures"]["fig4_grain_diameter_mm"]])


def groups_for_grains(grains_mm, bottom_only=False):
    chosen = []
    for grain in grains_mm:
        for group in CATALOG.groups_with_grain(float(grain)):
            if bottom_only and CATALOG.group_entry(group).is_fakir:
                continue
            chosen.append(group)
    return sorted(set(chosen))


def fig2_groups():
    return groups_for_grains(
        config["figures"]["fig2_grain_diameters_mm"], bottom_only=True
    )


def fig4_groups():
    return groups_for_grains([config["figures"]["fig4_grain_diameter_mm"]])


def forest_scenarios():
    return sorted(config["forest"]["scenarios"])


FOREST_REFERENCE_GRAIN_MM = config["forest"]["reference_grain_diameter_mm"]


def forest_reference_series():
    """The series of the grain size whose bottom fits describe the forest scenarios' material."""
    return series_with_grains([FOREST_REFERENCE_GRAIN_MM])


def first_forest_scenario():
    """The scenario Fig. 8 draws, with what computing it takes besides the fits."""
    names = forest_scenarios()
    if not names:
        return None
    return {
        "name": names[0],
        "settings": config["forest"]["scenarios"][names[0]],
        "reference_grain_mm": FOREST_REFERENCE_GRAIN_MM,
        "alpha": config["collapse"]["alpha"],
        "alpha_sd": config["collapse"]["alpha_sd"],
    }


def forest_scenario(wildcards):
    """One scenario's settings from config (forest.scenarios.<name>)."""
    return config["forest"]["scenarios"][wildcards.scenario]


# The experiment planner's scenarios (planning.smk): each one's chunks of checked replicates.

PLANNING = config.get("planning", {})
PLANNING_SCENARIOS = PLANNING.get("scenarios", {})
PLANNING_NAMES = "|".join(map(re.escape, PLANNING_SCENARIOS)) or "no-scenario"


def planning_checks(scenario):
    """{(runs per dataset, chunk index): replicates} of one scenario's checked answer."""
    s = PLANNING_SCENARIOS[scenario]
    runs = s.get("check_runs") or [s["runs_per_dataset"]]
    split = replicate_chunks(
        int(s.get("check_replicates", 0)), int(PLANNING.get("chunk_size", 25))
    )
    return {(int(r), i): list(c) for r in runs for i, c in enumerate(split)}


def planning_check_files(wildcards):
    return [
        f"results/planning/checks/{wildcards.scenario}/runs{runs}/chunk{i}.csv"
        for runs, i in planning_checks(wildcards.scenario)
    ]


def planning_chunk_minutes(wildcards):
    """About a second per dataset and replicate, doubled for a loaded node."""
    s = PLANNING_SCENARIOS[wildcards.scenario]
    n = len(
        planning_checks(wildcards.scenario)[(int(wildcards.runs), int(wildcards.chunk))]
    )
    datasets = len(s["grain_diameters_mm"]) * (1 + len(s.get("planes") or []))
    return 2 + (2 * n * datasets * int(wildcards.runs)) // (16 * 60)


# Figures: each one's inputs and settings (rule "figure" in figures.smk).


def fits_and_points(series):
    return {
        "points": series_files(series, "points.csv"),
        "fits": series_files(series, "fits.json"),
    }


def figure_data_inputs(figure):
    """The data files one figure plots (its code comes on top, in figure_inputs)."""
    if figure == "fig1":
        return {}
    if figure == "fig2":
        return fits_and_points(fig2_series())
    if figure == "fig3":
        return {"fits": series_files(SERIES, "fits.json")}
    if figure == "fig4":
        return fits_and_points(fig4_series())
    if figure in ("fig5", "fig6"):
        return {
            "points": "results/tables/collapse_points.csv",
            "summary": "results/collapse.json",
        }
    if figure == "fig7":
        return {
            "critical": "results/tables/critical_height.csv",
            "summary": "results/collapse.json",
        }
    if figure == "fig8":
        # The first forest scenario, computed from what its JSON is made of (not from the JSON,
        # so that an unchanged scenario redraws nothing).
        return {
            "fits": series_files(forest_reference_series(), "fits.json"),
            "summary": "results/collapse.json",
        }
    if figure == "model_residuals":
        # From the series, as the collapse job gathers them: it can start with the collapse.
        return fits_and_points(SERIES)
    raise ValueError(f"no figure named {figure!r}")


def figure_inputs(wildcards):
    return {
        **figure_data_inputs(wildcards.figure),
        "code": code("figures", FIGURE_SPECS[wildcards.figure].module),
    }


def figure_setting(key):
    """A configuration value one figure uses (None for the others), so that changing it redraws
    only that figure."""
    figures = config["figures"]
    used_by = {
        "geometry": ("fig1", figures["schematic"]),
        "grains_mm": ("fig2", figures["fig2_grain_diameters_mm"]),
        "grain_mm": ("fig4", figures["fig4_grain_diameter_mm"]),
        "alpha": ("fig7", config["collapse"]["alpha"]),
        "scenario": ("fig8", first_forest_scenario()),
    }

    def setting(wildcards):
        figure, value = used_by[key]
        return value if wildcards.figure == figure else None

    return setting


def figure_law(wildcards):
    return config["law"] if wildcards.figure in ("fig2", "fig4") else None


def figure_caption(wildcards):
    return FIGURE_SPECS[wildcards.figure].caption


def all_targets():
    targets = [
        "results/tables/fits.csv",
        "results/tables/critical_height.csv",
        "results/tables/model_comparison.csv",
        "results/collapse.json",
        "results/priors.json",
        "results/tables/fits_two_stage.csv",
        "results/collapse_two_stage.json",
        "results/validation.csv",
        "results/provenance.json",
    ]
    targets += expand(
        "results/figures/{figure}.{ext}", figure=FIGURE_SPECS, ext=["pdf", "png", "csv"]
    )
    targets += expand("results/tex/{name}.tex", name=TEX_TABLES)
    targets += expand("results/forest/{scenario}.json", scenario=forest_scenarios())
    if config.get("manuscript", True):
        if tex_available():
            targets.append("results/manuscript/manuscript.pdf")
        else:
            print(f"fakirplane: {TEX_INSTALL_HINT}", file=sys.stderr)
    return targets


def group_metadata_params(wildcards):
    """Validated metadata of a group's datasets (read once, at parse time)."""
    return {d: CATALOG.entries[d].metadata for d in CATALOG.groups[wildcards.group]}


def metadata_of_groups(groups):
    return {
        g: {d: CATALOG.entries[d].metadata for d in CATALOG.groups[g]} for g in groups
    }


def raw_files_of(groups):
    return [str(p) for g in groups for d in CATALOG.groups[g] for p in raw_files(d)]


def provenance_map():
    """Each result and the raw files it is computed from (fixed by the job graph)."""
    everything = raw_files_of(GROUPS)
    depends = {
        "results/figures/fig1.csv": [],
        "results/figures/fig2.csv": raw_files_of(fig2_groups()),
        "results/figures/fig3.csv": raw_files_of(CATALOG.bottom_groups()),
        "results/figures/fig4.csv": raw_files_of(fig4_groups()),
    }
    for name in ["fig5", "fig6", "fig7", "fig8"]:
        depends[f"results/figures/{name}.csv"] = everything
    for table in [
        "results/tables/fits.csv",
        "results/tables/fits_two_stage.csv",
        "results/collapse.json",
        "results/priors.json",
        "results/collapse_two_stage.json",
        "results/tables/critical_height.csv",
        "results/validation.csv",
    ]:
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
PUBLISHED_NAME = config.get("published") or "config/published.yaml"
PUBLISHED = user_or_workflow_file(config.get("published"), PUBLISHED_NAME)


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


def run_path(path):
    """A path as the rules name it: relative inside the working directory (so that a copy of the
    tree plans the same jobs), absolute outside it (a module, an installed package)."""
    path = Path(path)
    return os.path.relpath(path) if path.is_relative_to(Path.cwd()) else str(path)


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
