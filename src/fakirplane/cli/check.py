"""``python -m fakirplane check``: every check the workflow makes of raw logs, without Snakemake."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..domain import METADATA_FILE
from ..words import noun_for, plural


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="check raw avalanche logs (a raw-data folder, or dataset folders)",
        description="Check raw avalanche logs as the workflow would: every dataset.yaml against "
        "its schema, every avalanches.csv row by row, the mass balance of every run, duplicate "
        "datasets and the bottom reference of every fakir plane. Prints one line per dataset "
        "and every problem with its file, line and fix; exits 1 if there is any.",
    )
    parser.add_argument(
        "folders",
        nargs="+",
        type=Path,
        help="a raw-data folder (one sub-folder per dataset) or dataset folders",
    )
    parser.add_argument(
        "--pool-duplicates",
        action="store_true",
        help="accept datasets of the same grain size and plane (the workflow pools them)",
    )
    parser.add_argument(
        "--detection",
        type=Path,
        metavar="CONFIG.yaml",
        help="a config file whose 'detection' block sets how the avalanches of traces are "
        "found (default: the detector's defaults)",
    )
    parser.add_argument("--warn-fraction", type=float, help="mass-balance warning level")
    parser.add_argument("--error-fraction", type=float, help="mass-balance error limit")
    parser.set_defaults(run=run)


def _dataset_folders(folders: list[Path]) -> list[Path]:
    """The dataset folders named on the command line, or found one level below a raw-data folder
    (every folder holding a dataset.yaml; a folder holding none is checked as a dataset, so that
    its missing files are reported)."""
    found = []
    for folder in folders:
        inside = (
            sorted(p.parent for p in folder.glob(f"*/{METADATA_FILE}")) if folder.is_dir() else []
        )
        if (folder / METADATA_FILE).is_file() or not inside:
            found.append(folder)
        else:
            found += inside
    return found


def run(args: argparse.Namespace) -> int:
    from ..domain import SOURCE_TRACES, Entry, build_catalog
    from ..errors import InputError
    from ..io.logs import dataset_source, load_dataset
    from ..science.likelihood.censoring import INFERRED, UNKNOWN, run_ends, tilt_limit
    from ..science.thickness.weighings import mass_balance, mass_balance_problems
    from ..traces import load_traces_dataset

    limits = {
        k: v
        for k, v in (("warn_fraction", args.warn_fraction), ("error_fraction", args.error_fraction))
        if v is not None
    }
    status = 0

    def report(error: InputError) -> None:
        nonlocal status
        print(error.render(), file=sys.stderr)
        status = 1

    try:
        detection = _detection_settings(args.detection)
    except InputError as error:
        print(error.render(), file=sys.stderr)
        return 1
    datasets = _dataset_folders(list(args.folders))
    loaded = []
    for folder in datasets:
        try:
            dataset = (
                load_traces_dataset(folder, detection)
                if dataset_source(folder)[0] == SOURCE_TRACES
                else load_dataset(folder)
            )
        except InputError as error:
            report(error)
            continue
        loaded.append(dataset)
        qc = mass_balance(dataset, **limits)
        problems = mass_balance_problems(dataset, qc)
        if problems:
            report(InputError(problems, title="mass balance does not close"))
            continue
        n_avalanches = int((dataset.events.event == "avalanche").sum())
        grades = ", ".join(f"{s}: {n}" for s, n in qc.status.value_counts().sort_index().items())
        limit = tilt_limit(dataset)
        ends = run_ends(dataset, limit)["run_end"].value_counts().sort_index()
        ended = ", ".join(f"{s}: {n}" for s, n in ends.items()) or "no residual rows"
        print(
            f"ok: {dataset.id}: {len(qc)} runs, {n_avalanches} avalanches; mass balance {grades}; "
            f"run ends {ended}"
        )
        if dataset.detection is not None:
            _report_detection(dataset)
        if limit.source == INFERRED:
            print(f"note: {limit.note(dataset.id)}")
        if UNKNOWN in ends.index:
            n_unknown = int(ends[UNKNOWN])
            print(
                f"warning: {dataset.id}: the end of {plural(n_unknown, 'run', in_words=False)} "
                f"{noun_for(n_unknown, 'is', 'are')} unknown (no "
                "max_tilt_deg in dataset.yaml and none the runs show, or an empty residual "
                "angle): a layer left at rest at the tilt limit cannot enter the fits as censored"
            )
    try:
        # Duplicates and references across every dataset that loaded.
        build_catalog(
            [Entry(d.id, d.folder, d.metadata, d.source) for d in loaded],
            pool_duplicates=args.pool_duplicates,
        )
    except InputError as error:
        report(error)
    return status


def _detection_settings(path: Path | None) -> dict | None:
    """The 'detection' block of a config file, checked (an InputError names what is wrong)."""
    if path is None:
        return None
    import yaml

    from ..errors import InputError, Problem
    from ..io.yamlsafe import yaml_syntax_problem
    from ..resources import safe_load
    from ..science.detection.choice import detection_of

    try:
        config = safe_load(path.read_text(encoding="utf-8")) or {}
    except OSError as error:
        problem = Problem(str(path), f"cannot read: {error.strerror}", "check the path")
        raise InputError([problem], "invalid config file") from None
    except yaml.YAMLError as error:
        raise InputError([yaml_syntax_problem(str(path), error)], "invalid config file") from None
    options = (config.get("detection") if isinstance(config, dict) else None) or {}
    detection_of(options, f"{path} (detection)")
    return options


def _report_detection(dataset) -> None:
    """Per run of a traces dataset: its events, its closure and the events the detector is
    unsure of."""
    detections, summary, lag = dataset.detection
    print(f"  {dataset.id}: avalanches detected from traces (run: events, closure, unsure)")
    spread = (
        f" (sd {lag['lag_sd_s']:.3g} s, {lag['lag_episodes']} episodes)" if lag["lag_sd_s"] else ""
    )
    print(f"    onsets less a balance lag of {lag['lag_s']:.3g} s, {lag['lag_source']}{spread}")
    for row in summary.itertuples(index=False):
        unsure = detections[(detections["run"] == row.run) & (detections["flags"] != "")]
        listed = "; ".join(
            f"#{int(e.avalanche)} at {e.onset_angle_deg:.2f} deg, {e.mass_g:.3g} g: {e.flags}"
            for e in unsure.itertuples(index=False)
        )
        print(
            f"    run {int(row.run)}: {int(row.n_events)} events, closure {row.closure_g:+.3g} g "
            f"({100 * row.closure_fraction:+.2f} % of the pour), noise {row.noise_sd_g:.3g} g, "
            f"drift {row.drift_g_per_min:+.3g} g/min; unsure: {listed or 'none'}"
        )
