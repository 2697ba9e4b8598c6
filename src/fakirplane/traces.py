"""Datasets given as balance traces: read, their avalanches detected, loaded as any dataset.

The one place that joins the trace files (``io.traces``), the detector
(``science.detection.detector``) and the loader (``io.logs``): the workflow's detect job and
``python -m fakirplane check`` call it, and the fits read the event table it writes, so that the
fits never run the detector.
"""

from __future__ import annotations

from pathlib import Path

from .errors import InputError
from .io.events import format_avalanches
from .io.logs import Dataset, load_dataset
from .io.traces import read_traces
from .science.detection.choice import detection_of
from .science.detection.lag import detect_with_lag


def load_traces_dataset(folder: str | Path, detection: dict | None = None) -> Dataset:
    """A dataset given as traces, its avalanches detected with the ``detection`` settings (the
    config's ``detection`` block; None: the defaults).  ``Dataset.detection`` holds the
    detections, the run summary and the lag taken off the onsets (its value, sd and source:
    ``science.detection.lag``); every problem of every file is one InputError."""
    folder = Path(folder)
    metadata, problems = {}, []
    try:
        metadata = load_dataset(folder, detected=(None, None)).metadata  # folder and metadata
    except InputError as error:
        problems = list(error.problems)
    runs, traces, trace_problems = read_traces(folder, metadata.get("balance_range_g"))
    problems += trace_problems
    if problems:
        raise InputError(problems, title=f"cannot load dataset {folder}")
    chosen = detection_of(detection, "the detection settings", metadata.get("balance_lag_s"))
    events, detections, summary, lag = detect_with_lag(
        runs,
        traces,
        chosen,
        metadata.get("balance_lag_s"),
        chosen.estimate_lag,
        angle_resolution_deg=metadata["angle_resolution_deg"],
        balance_resolution_g=metadata["balance_resolution_g"],
    )
    return load_dataset(
        folder, detected=(format_avalanches(events, metadata), (detections, summary, lag))
    )
