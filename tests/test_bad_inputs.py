"""Malformed raw data, end to end: the corpus in tests/bad_inputs/ run through the real workflow.

Each case folder is a complete ``raw_data`` folder (one bad dataset, plus whatever the job graph
needs to reach the check) and an ``expect.yaml``:

    about:     what is wrong, in one line
    fails_at:  "parse" (dataset discovery, before any job) or "data" (the job of the dataset's
               series, which loads its logs)
    failing:   dataset ids whose outputs must never appear in results/
    fragments: text the message must contain (file, line or key, what is wrong, how to fix)
    config:    optional extra config (e.g. include/exclude lists)

Every case must make snakemake exit non-zero with those fragments, no Python traceback, no byte
of the input changed and no file (partial or not) left in results/.
"""

from __future__ import annotations

import csv
import hashlib
import io
import shutil
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import (
    REPO,
    copy_of_build,
    copy_repo,
    run_workflow_script,
    snakemake,
    workflow_env,
)

from fakirplane.domain import SOURCE_TRACES
from fakirplane.errors import InputError
from fakirplane.io.logs import dataset_source, discover, load_dataset
from fakirplane.report.figures import paper_figures
from fakirplane.science.thickness.weighings import mass_balance, mass_balance_problems
from fakirplane.traces import load_traces_dataset

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
CASES = sorted(p.parent.name for p in CORPUS.glob("*/expect.yaml"))
TARGET = "results/tables/fits.csv"


def expectation(case: str) -> dict:
    return yaml.safe_load((CORPUS / case / "expect.yaml").read_text(encoding="utf-8"))


def tree_digest(root: Path) -> dict[str, str]:
    """SHA-256 of every file under root, by relative path (new or removed files show up too)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def files_under(root: Path) -> list[str]:
    """Every regular file under root, hidden temporaries included."""
    if not root.exists():
        return []
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def new_results(work: Path) -> list[str]:
    """Files under results/ that a run wrote: all but the committed study tables a copy holds."""
    return [f for f in files_under(work / "results") if not f.startswith("benchmarks/")]


def run_workflow(workdir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run snakemake in its own process group; on timeout kill the whole group (jobs included)."""
    try:
        return snakemake(*args, cwd=workdir, env=workflow_env(workdir), timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"snakemake did not finish within {timeout} s: {' '.join(args)}")


def series_of(raw: Path, dataset_id: str, **selection) -> str:
    """The series (grain size) whose job loads a dataset of this raw-data folder."""
    catalog = discover(raw, **selection)
    return catalog.series_of(catalog.group_of(dataset_id))


def config_args(raw: Path, extra: dict | None, workdir: Path) -> list[str]:
    args = ["--config", f"raw_data={raw}", "validate=false", "manuscript=false"]
    if extra:
        path = workdir / "extra_config.yaml"
        path.write_text(yaml.safe_dump(extra), encoding="utf-8")
        args = ["--configfile", str(path), *args]
    return args


# --------------------------------------------------------------------------------------------
# the corpus itself
# --------------------------------------------------------------------------------------------


def test_corpus_is_complete_and_small():
    assert len(CASES) >= 20
    # the cases run to their job's refusal are cases a job refuses, at least 8 of them slips
    assert len(UNIT_AND_PLAUSIBILITY_SLIPS) >= 8
    assert all(expectation(case)["fails_at"] == "data" for case in RUN_TO_THEIR_JOB)
    for case in CASES:
        exp = expectation(case)
        assert set(exp) <= {"about", "fails_at", "failing", "fragments", "config"}, case
        assert exp["about"] and exp["fragments"], case
        assert exp["fails_at"] in ("parse", "data"), case
        datasets = [p for p in (CORPUS / case).iterdir() if p.is_dir()]
        assert datasets, case
        for path in (CORPUS / case).rglob("*"):
            if path.is_file():
                assert path.stat().st_size < 2000, path


@pytest.mark.parametrize("case", CASES)
def test_loader_rejects_case(case):
    """The library alone (what the workflow runs at parse time and in the data job)."""
    exp = expectation(case)
    settings = yaml.safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    root = CORPUS / case
    with pytest.raises(InputError) as caught:
        catalog = discover(root, **(exp.get("config") or {}))
        assert exp["fails_at"] == "data", f"{case}: discovery accepted a case meant to fail there"
        for dataset_id in catalog.entries:
            # as the data jobs do: load (detect, for traces; raises), then refuse a mass
            # balance that does not close
            folder = root / dataset_id
            if dataset_source(folder)[0] == SOURCE_TRACES:
                ds = load_traces_dataset(folder)
            else:
                ds = load_dataset(folder)
            problems = mass_balance_problems(ds, mass_balance(ds, **settings["mass_balance"]))
            if problems:
                raise InputError(problems, title="mass balance does not close")
    text = caught.value.render()
    for fragment in exp["fragments"]:
        assert fragment in text, f"{case}: {fragment!r} not in\n{text}"
    assert all(p.fix for p in caught.value.problems), text


# The cases refused by a job that run to that refusal through the workflow: every unit or
# plausibility slip (a mass, length or angle in the wrong unit, a layer thinner than a grain, a
# balance beyond its range), and one case for each other way a job refuses its data (the event
# table's loader with several problems, the series' mass balance, the traces' loader with
# several problems). Every other case refused by a job is planned (a dry run: the workflow reads
# it at parse time and plans the job without a word) and its refusal, by the same functions the
# job calls, is test_loader_rejects_case's (and `fakirplane check`'s, tests/test_deploy.py); a
# job's refusal reaches the terminal and its log by the one path of io/script.py whatever the
# problem.
UNIT_AND_PLAUSIBILITY_SLIPS = {
    "grain_in_centimetres",
    "masses_in_kilograms",
    "masses_in_milligrams",
    "plane_in_centimetres",
    "pour_thinner_than_a_grain",
    "radians",
    "run_in_kilograms",
    "trace_flat_top",
    "trace_mass_in_kg",
    "trace_mass_kg_column",
    "trace_spike_beyond_range",
}
RUN_TO_THEIR_JOB = UNIT_AND_PLAUSIBILITY_SLIPS | {
    "several_problems",
    "mass_balance",
    "trace_several_problems",
}


def run_through(case: str) -> bool:
    """Whether a case runs through the workflow to its refusal (else it is planned only)."""
    return expectation(case)["fails_at"] == "parse" or case in RUN_TO_THEIR_JOB


@pytest.fixture(scope="session")
def corpus_runs(tmp_path_factory) -> dict:
    """Every case through the real workflow, two at a time (each run is one process on one
    core, most of it Snakemake's start), to its refusal or, for a case refused by a job not in
    RUN_TO_THEIR_JOB, as a dry run: {case: (work, raw, digest of raw before, result)}."""
    from concurrent.futures import ThreadPoolExecutor

    # The folders are made before the threads start: pytest's first mktemp of a session creates
    # its base folder, which two threads at once would both try to make.
    roots = {case: tmp_path_factory.mktemp(case) for case in CASES}

    def one(case):
        exp = expectation(case)
        root = roots[case]
        work = copy_repo(root / "repo", raw_data=False)
        raw = root / "raw"
        shutil.copytree(CORPUS / case, raw)
        before = tree_digest(raw)
        args = config_args(raw, exp.get("config"), root)
        planned = [] if run_through(case) else ["--dry-run"]
        return work, raw, before, run_workflow(work, "--cores", "1", *planned, *args, "--", TARGET)

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(CASES, pool.map(one, CASES), strict=True))


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_workflow_rejects_case(case, corpus_runs):
    exp = expectation(case)
    work, raw, before, proc = corpus_runs[case]
    assert before == tree_digest(CORPUS / case)
    output = proc.stdout + proc.stderr
    if not run_through(case):
        assert_planned_for_its_job(case, exp, raw, before, work, proc)
        return

    assert proc.returncode != 0, output[-3000:]
    for fragment in exp["fragments"]:
        assert fragment in output, f"{fragment!r} not in the output:\n{output[-4000:]}"
    assert "fix:" in output
    assert "Traceback" not in output, output[-4000:]
    assert tree_digest(raw) == before, "the raw data were modified"
    assert new_results(work) == [], "files left in results/"
    if exp["fails_at"] == "parse":
        assert "Building DAG of jobs" not in output, "the error should come before any job"
        assert files_under(work / "logs") == []
    for dataset_id in exp.get("failing", []):
        log = (work / refusing_job_log(raw, dataset_id, exp)).read_text(encoding="utf-8")
        for fragment in exp["fragments"]:
            assert fragment in log, f"{fragment!r} not in the job log:\n{log}"
        assert "Traceback" not in log


def refusing_job_log(raw: Path, dataset_id: str, exp: dict) -> str:
    """The log, relative to the run's folder, of the job that refuses a failing dataset: its
    series job, or its detect job for balance traces."""
    series = series_of(raw, dataset_id, **(exp.get("config") or {}))
    if dataset_source(raw / dataset_id)[0] == SOURCE_TRACES:
        return f"logs/detect/{series}/{dataset_id}.log"
    return f"logs/series/{series}.log"


def assert_planned_for_its_job(case, exp, raw, before, work, proc):
    """A case refused by a job, planned: the parse and the DAG pass without a traceback and
    without writing anything, and the job that refuses each failing dataset is planned."""
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output[-3000:]
    assert "Traceback" not in output, output[-4000:]
    assert tree_digest(raw) == before, "the raw data were modified"
    assert new_results(work) == [], "files written by a dry run"
    for dataset_id in exp["failing"]:
        job_log = refusing_job_log(raw, dataset_id, exp)
        assert f"log: {job_log}" in output, f"{case}: no job planned with {job_log}"


# --------------------------------------------------------------------------------------------
# valid variants of the format: column order, CRLF and a byte-order mark
# --------------------------------------------------------------------------------------------


def _rewrite_csv(source: Path, dest: Path, order: list[str] | None, crlf: bool, bom: bool):
    rows = list(csv.reader(io.StringIO(source.read_text(encoding="utf-8"))))
    header = rows[0]
    index = [header.index(c) for c in (order or header)]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n" if crlf else "\n")
    for row in rows:
        writer.writerow([row[i] for i in index])
    data = buffer.getvalue().encode("utf-8")
    dest.write_bytes(b"\xef\xbb\xbf" + data if bom else data)


@pytest.mark.e2e
def test_column_order_crlf_and_bom_give_identical_points(tmp_path):
    """Columns are matched by name: any order (and CRLF, BOM) loads to the same points."""
    work = copy_repo(tmp_path / "repo", raw_data=False)
    source = REPO / "raw_data" / "dg0.75_bottom"
    raw = tmp_path / "raw"
    variants = {
        "plain": dict(order=None, crlf=False, bom=False),
        "swapped": dict(order=["mass_g", "angle_deg", "event", "run"], crlf=False, bom=False),
        "crlf_bom": dict(order=None, crlf=True, bom=True),
    }
    for name, how in variants.items():
        (raw / name).mkdir(parents=True)
        shutil.copy(source / "dataset.yaml", raw / name / "dataset.yaml")
        _rewrite_csv(source / "avalanches.csv", raw / name / "avalanches.csv", **how)
    series = series_of(raw, "plain", pool_duplicates=True)  # the three are one pooled group
    targets = [f"results/series/{series}/{f}" for f in ("points.csv", "qc.csv")]
    proc = run_workflow(
        work,
        "--cores",
        "1",
        *config_args(raw, {"pool_duplicates": True}, tmp_path),
        "--",
        *targets,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stdout + proc.stderr
    points = pd.read_csv(work / targets[0])
    qc = pd.read_csv(work / targets[1])
    plain = points[points["dataset"] == "plain"].reset_index(drop=True)
    plain_qc = qc[qc["dataset"] == "plain"].drop(columns="dataset").reset_index(drop=True)
    assert len(plain) == 2 * (pd.read_csv(source / "avalanches.csv")["event"] == "avalanche").sum()
    for name in ("swapped", "crlf_bom"):
        other = points[points["dataset"] == name].reset_index(drop=True)
        assert len(other) == len(plain)
        pd.testing.assert_frame_equal(
            other.drop(columns="dataset"), plain.drop(columns="dataset"), check_exact=True
        )
        other_qc = qc[qc["dataset"] == name].drop(columns="dataset").reset_index(drop=True)
        pd.testing.assert_frame_equal(other_qc, plain_qc, check_exact=True)


# --------------------------------------------------------------------------------------------
# a huge avalanches.csv (made at test time, never committed)
# --------------------------------------------------------------------------------------------

HUGE_BYTES = 50_000_000


def _write_huge(folder: Path, bad_pour: bool, n_bytes: int = HUGE_BYTES) -> int:
    """A log of many well-formed runs (or with every pour written '150,0'); n avalanches."""
    folder.mkdir(parents=True)
    shutil.copy(CORPUS / "negative_mass" / "neg" / "dataset.yaml", folder / "dataset.yaml")
    pour = '"150,0"' if bad_pour else "150.0"
    body = "".join(f"{{run}},avalanche,{24 + 0.5 * i:.1f},10.0\n" for i in range(12))
    with open(folder / "avalanches.csv", "w", encoding="utf-8") as handle:
        handle.write("run,event,angle_deg,mass_g\n")
        run, size = 0, 0
        while size < n_bytes:
            run += 1
            chunk = f"{run},pour,0,{pour}\n" + body.format(run=run) + f"{run},residual,,30.0\n"
            handle.write(chunk)
            size += len(chunk)
    return 12 * run


@pytest.mark.e2e
@pytest.mark.slow
def test_huge_log_is_refused_or_handled_quickly(tmp_path):
    work = copy_repo(tmp_path / "repo", raw_data=False)
    n_avalanches = _write_huge(tmp_path / "raw" / "huge", bad_pour=False)
    target = f"results/series/{series_of(tmp_path / 'raw', 'huge')}/points.csv"
    started = time.monotonic()
    # The timeout is the check: a size limit answers in seconds, a vectorised loader in tens.
    proc = run_workflow(
        work,
        "--cores",
        "1",
        *config_args(tmp_path / "raw", None, tmp_path),
        "--",
        target,
        timeout=90,
    )
    print(f"huge log: exit {proc.returncode} after {time.monotonic() - started:.1f} s")
    output = proc.stdout + proc.stderr
    assert "Traceback" not in output
    if proc.returncode == 0:
        points = pd.read_csv(work / target, usecols=["curve"])
        assert len(points) == 2 * n_avalanches
    else:
        assert "avalanches.csv" in output and "fix:" in output
        assert new_results(work) == []


@pytest.mark.e2e
@pytest.mark.slow
def test_huge_bad_log_gives_a_bounded_message(tmp_path):
    """Thousands of the same mistake, in a file under the size limit: a message of bounded size."""
    work = copy_repo(tmp_path / "repo", raw_data=False)
    _write_huge(tmp_path / "raw" / "huge", bad_pour=True, n_bytes=3_000_000)
    series = series_of(tmp_path / "raw", "huge")
    proc = run_workflow(
        work,
        "--cores",
        "1",
        *config_args(tmp_path / "raw", None, tmp_path),
        "--",
        f"results/series/{series}/points.csv",
        timeout=120,
    )
    output = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "Traceback" not in output
    assert "avalanches.csv, line 2, column 'mass_g'" in output
    assert "more (the first 50 are shown)" in output
    assert new_results(work) == []
    log = (work / f"logs/series/{series}.log").read_text(encoding="utf-8")
    assert len(log) < 200_000, f"the job log is {len(log)} characters"
    assert len(output) < 400_000, f"the terminal output is {len(output)} characters"


# --------------------------------------------------------------------------------------------
# valid but hostile metadata text: printed literally in the LaTeX tables and the manuscript
# --------------------------------------------------------------------------------------------

MANUSCRIPT = "results/manuscript/manuscript.pdf"
HOSTILE = r"Hostile: 50% & $5 #1 a_b {x} ~y ^z \input{/etc/hostname} \textbf{bold}"


@pytest.mark.e2e
@pytest.mark.slow
def test_hostile_description_is_printed_literally(built_repo, tmp_path):
    """The description reaches the datasets table and the manuscript, not the figures: after
    the edit, the jobs up to the tables run, the figures are marked up to date (--touch: no
    figure shows a description) and the manuscript job compiles the new table."""
    work = copy_of_build(built_repo, tmp_path / "build")
    meta = work / "raw_data" / "dg0.75_bottom" / "dataset.yaml"
    lines = meta.read_text(encoding="utf-8").splitlines(keepends=True)
    lines = [
        "description: " + yaml.safe_dump(HOSTILE, default_style="'").strip() + "\n"
        if line.startswith("description:")
        else line
        for line in lines
    ]
    meta.write_text("".join(lines), encoding="utf-8")
    assert yaml.safe_load(meta.read_text(encoding="utf-8"))["description"] == HOSTILE

    table = "results/tex/datasets_table.tex"
    proc = run_workflow(work, "--cores", "2", table, timeout=900)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    assert "Traceback" not in proc.stdout + proc.stderr
    tex = (work / table).read_text(encoding="utf-8")
    assert HOSTILE not in tex
    assert r"50\% \& \$5 \#1 a\_b \{x\}" in tex
    assert r"\textbackslash{}input\{/etc/hostname\}" in tex
    assert r"\textbackslash{}textbf\{bold\}" in tex

    if not (shutil.which("latexmk") and shutil.which("pdftotext")):
        pytest.skip("no TeX or pdftotext: the LaTeX source was checked, the PDF was not built")
    figures = [f"results/figures/{name}.pdf" for name in paper_figures()]
    for args in (["--touch", *figures], [MANUSCRIPT]):
        proc = run_workflow(work, "--cores", "2", *args, timeout=900)
        output = proc.stdout + proc.stderr
        assert proc.returncode == 0 and "Traceback" not in output, output[-4000:]
    # compiled again with the new table, and only that
    assert "rule manuscript:" in output and "rule figure:" not in output, output[-4000:]
    pdf = work / MANUSCRIPT
    text = subprocess.run(
        ["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    flat = " ".join(text.split())
    assert "50% & $5 #1 a_b {x}" in flat
    assert "input{/etc/hostname}" in flat and "textbf{bold}" in flat


# A YAML file the parser refuses: an unclosed flow list, found on line 3.
BROKEN_YAML = "seed: 1\nlist: [1, 2\nnext: 3\n"


def _broken_yaml_message(tmp_path: Path, read) -> str:
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN_YAML, encoding="utf-8")
    with pytest.raises(InputError) as caught:
        read(path)
    return caught.value.render()


@pytest.mark.parametrize(
    "reader", ["validation file", "bench config", "trace options", "design", "check config"]
)
def test_a_yaml_syntax_error_names_the_file_and_its_line(tmp_path, reader):
    from fakirplane.bench.params import load_config
    from fakirplane.cli.bench import _trace_options
    from fakirplane.cli.check import _detection_settings
    from fakirplane.cli.plan import _read_yaml
    from fakirplane.validate import load_validation_file

    read = {
        "validation file": load_validation_file,
        "bench config": load_config,
        "trace options": lambda path: _trace_options(str(path)),
        "design": _read_yaml,
        "check config": _detection_settings,
    }[reader]
    message = _broken_yaml_message(tmp_path, read)
    assert f"{tmp_path / 'broken.yaml'}, line 3: " in message, message
    assert "YAML" in message and "fix" in message, message
    # the parser's one-line complaint, not its several-line report with a caret
    assert "did not find expected ',' or ']'" in message and "^" not in message, message


def test_a_yaml_syntax_error_in_the_study_calibration_names_the_file_and_its_line(tmp_path):
    from types import SimpleNamespace

    # the study script run as Snakemake runs it, on a calibration the parser refuses
    path, log = tmp_path / "broken.yaml", tmp_path / "study.log"
    path.write_text(BROKEN_YAML, encoding="utf-8")
    job = SimpleNamespace(
        rule="study_chunk", input=SimpleNamespace(calibration=str(path)), log=[str(log)]
    )
    with pytest.raises(SystemExit) as exited:
        run_workflow_script("study", job)
    message = log.read_text(encoding="utf-8")
    assert exited.value.code == 1
    assert f"{path}, line 3: the calibration is not valid YAML" in message, message
    assert "did not find expected ',' or ']'" in message and "Traceback" not in message
