"""The speed/accuracy study through a local one-node SLURM cluster, at two sizes: wall time
against replicate count, the overhead each SLURM job adds, and what a large study would cost.

    .venv/bin/python benchmarks/slurm_scale.py                  # 4 and 32 replicates
    .venv/bin/python benchmarks/slurm_scale.py --sizes 8 64 --chunk-sizes 2 16

Needs root (the cluster of .ci/slurm/ is started here when none is running, and stopped again at
the end). Each size runs in a fresh copy of the workflow, once locally (--cores 2) and once with
--executor slurm through profiles/slurm, with the covariance method only (the fastest, so the
overhead is what shows). Each SLURM job's life is split, from SLURM's own record (squeue, kept
for MinJobAge) and the job's log, into:

    queue    submission -> start              (the scheduler's wait)
    startup  start -> the rule's code begins  (sbatch shell, Snakemake, srun, Snakemake again)
    work     the rule's code
    finish   the code's end -> SLURM's end     (Snakemake closing, output checks)
    poll     SLURM's end -> Snakemake noticing (the executor plugin's polling interval)

overhead = startup + finish + poll: what a job costs beyond its work on an idle cluster. The
queue wait is reported apart: on this one 2-CPU node it is mostly a job waiting for the jobs
before it to free a CPU, on a real cluster it is the site's queue. Timestamps have a resolution
of one second. The extrapolation assumes the work per replicate measured here, the
overhead per job measured here (an idle cluster: a busy one adds its queue wait) and one job per
core; it is printed, and written with the measurements as CSV (--out).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import re
import statistics
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import yaml

from fakirplane.resources import safe_load

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from conftest import copy_repo, snakemake_cmd  # noqa: E402

CI_SLURM = REPO / ".ci" / "slurm"
STAMP = re.compile(r"^\s*\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]")
SUBMITTED = re.compile(r"Job (\S+) has been submitted with SLURM jobid (\d+)")
FINISHED = re.compile(r"Finished jobid: (\S+) \(Rule: (\w+)\)")
RUN_ID = re.compile(r"SLURM run ID: (\S+)")
LOCAL_CLUSTER_FLAGS = [
    "--slurm-status-command",
    "squeue",
    "--slurm-init-seconds-before-status-checks",
    "2",
    "--slurm-keep-successful-logs",
    "--cores",
    "2",
]


def parse_stamp(text: str) -> float:
    return datetime.strptime(" ".join(text.split()), "%a %b %d %H:%M:%S %Y").timestamp()


def study_config(n_replicates: int, chunk_size: int) -> str:
    return f"study={{n_replicates: {n_replicates}, chunk_size: {chunk_size}}}"


def prepare(dest: Path) -> Path:
    work = copy_repo(dest)
    snakefile = work / "workflow" / "Snakefile"
    if "study.smk" not in snakefile.read_text():
        # The rule file exists; older checkouts did not include it in the Snakefile yet.
        print("note: workflow/rules/study.smk included into the copy's Snakefile", file=sys.stderr)
        with snakefile.open("a") as handle:
            handle.write('\ninclude: "rules/study.smk"\n')
    # Only the covariance method: --config would merge into the configured list of methods.
    config_file = work / "config" / "config.yaml"
    config = safe_load(config_file.read_text())
    config.setdefault("study", {})["methods"] = {"covariance": [None]}
    config_file.write_text(yaml.safe_dump(config, sort_keys=False))
    return work


def run(work: Path, args: list[str], limit_s: int) -> tuple[subprocess.CompletedProcess, float]:
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    started = time.monotonic()
    proc = subprocess.run(
        ["timeout", "-s", "KILL", str(limit_s), *snakemake_cmd(), *args],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
    )
    seconds = time.monotonic() - started
    if proc.returncode != 0:
        sys.exit(f"snakemake failed ({proc.returncode}) in {work}:\n{proc.stderr[-4000:]}")
    return proc, seconds


def main_log_events(log: str) -> tuple[str, dict[str, float], dict[str, float]]:
    """Run id; SLURM job id -> time submitted and time Snakemake saw it finish."""
    run_id, now = None, None
    submitted, finished, slurm_of = {}, {}, {}
    for line in log.splitlines():
        if m := STAMP.match(line):
            now = parse_stamp(m.group(1))
        elif m := RUN_ID.search(line):
            run_id = m.group(1)
        elif m := SUBMITTED.search(line):
            slurm_of[m.group(1)] = m.group(2)
            submitted[m.group(2)] = now
        elif (m := FINISHED.search(line)) and m.group(1) in slurm_of:
            finished.setdefault(slurm_of[m.group(1)], now)
    return run_id, submitted, finished


def slurm_records(run_id: str) -> list[dict]:
    out = subprocess.run(
        ["squeue", "-h", "-t", "all", "--name", run_id, "-o", "%i|%k|%V|%S|%e|%T"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    records = []
    for line in out.splitlines():
        job, comment, submit, start, end, state = line.split("|")
        stamp = [datetime.fromisoformat(s).timestamp() for s in (submit, start, end)]
        records.append(
            dict(
                job=job,
                rule=comment.removeprefix("rule_").split("_wildcards")[0],
                submit=stamp[0],
                start=stamp[1],
                end=stamp[2],
                state=state,
            )
        )
    return records


def work_span(job_log: Path, rule: str) -> tuple[float, float]:
    """When the rule's own code began and ended, from the innermost Snakemake of the job log."""
    now, begin, end = None, None, None
    for line in job_log.read_text().splitlines():
        if m := STAMP.match(line):
            now = parse_stamp(m.group(1))
        elif line.strip() == f"localrule {rule}:":
            begin, end = now, None
        elif begin is not None and end is None and FINISHED.search(line):
            end = now
    if begin is None or end is None:
        raise ValueError(f"no start/end of rule {rule} in {job_log}")
    return begin, end


def job_breakdown(work: Path, log: str) -> list[dict]:
    run_id, submitted, noticed = main_log_events(log)
    rows = []
    for rec in slurm_records(run_id):
        job_log = next((work / ".snakemake/slurm_logs").rglob(f"{rec['job']}.log"))
        begin, end = work_span(job_log, rec["rule"])
        seen = noticed.get(rec["job"], rec["end"])
        row = dict(
            slurm_job=rec["job"],
            rule=rec["rule"],
            queue_s=rec["start"] - submitted.get(rec["job"], rec["submit"]),
            startup_s=begin - rec["start"],
            work_s=end - begin,
            finish_s=rec["end"] - end,
            poll_s=seen - rec["end"],
        )
        row["overhead_s"] = row["startup_s"] + row["finish_s"] + row["poll_s"]
        rows.append(row)
    return rows


def ensure_cluster(state: str) -> bool:
    """Start the local cluster unless one answers; True when started here."""
    ping = subprocess.run(["scontrol", "ping"], capture_output=True, text=True)
    if ping.returncode == 0 and "UP" in ping.stdout:
        return False
    subprocess.run(["bash", str(CI_SLURM / "install.sh")], check=True)
    subprocess.run(
        ["bash", str(CI_SLURM / "start.sh")], check=True, env={**os.environ, "STATE": state}
    )
    return True


def measure(base: Path, n: int, chunk: int, limit_s: int) -> tuple[dict, list[dict]]:
    config = ["--config", study_config(n, chunk)]
    local = prepare(base / f"local_{n}")
    _, local_s = run(local, ["study", *config], limit_s)
    cluster = prepare(base / f"slurm_{n}")
    proc, slurm_s = run(
        cluster,
        [
            "study",
            "--executor",
            "slurm",
            "--workflow-profile",
            "profiles/slurm",
            *LOCAL_CLUSTER_FLAGS,
            *config,
        ],
        limit_s,
    )
    jobs = job_breakdown(cluster, proc.stdout + proc.stderr)
    chunks = [j for j in jobs if j["rule"] == "study_chunk"]
    summary = dict(
        n_replicates=n,
        chunk_size=chunk,
        n_jobs=len(jobs),
        wall_local_s=round(local_s, 1),
        wall_slurm_s=round(slurm_s, 1),
        work_per_chunk_job_s=statistics.mean(j["work_s"] for j in chunks),
        overhead_per_job_s=statistics.mean(j["overhead_s"] for j in jobs),
        **{
            f"{k}_per_job_s": statistics.mean(j[f"{k}_s"] for j in jobs)
            for k in ("queue", "startup", "finish", "poll")
        },
    )
    return summary, jobs


def extrapolate(
    summaries: list[dict], n_target: int, nodes: list[int], cores_per_node: int, max_chunks: int
) -> list[dict]:
    """Wall time of an n_target study: waves of chunk jobs, one per core, then the gather.

    The study makes at most max_chunks jobs per method setting, so beyond max_chunks cores more
    nodes do not help: raise max_chunks with the cluster.
    """
    a, b = summaries[0], summaries[-1]
    # work(chunk) = fixed + per_replicate * chunk, from the two chunk sizes measured; where the
    # one-second timestamps cannot resolve a slope, charge all of the larger job's work to its
    # replicates (an upper bound).
    slope = (b["work_per_chunk_job_s"] - a["work_per_chunk_job_s"]) / max(
        b["chunk_size"] - a["chunk_size"], 1
    )
    per_rep = slope if slope > 0 else b["work_per_chunk_job_s"] / b["chunk_size"]
    fixed = max(b["work_per_chunk_job_s"] - per_rep * b["chunk_size"], 0.0)
    overhead = max(s["overhead_per_job_s"] for s in summaries)
    chunk = max(b["chunk_size"], math.ceil(n_target / max_chunks))
    n_jobs = math.ceil(n_target / chunk)
    rows = []
    for n_nodes in nodes:
        waves = math.ceil(n_jobs / (n_nodes * cores_per_node))
        wall = waves * (overhead + fixed + per_rep * chunk) + 2 * overhead
        rows.append(
            dict(
                n_replicates=n_target,
                nodes=n_nodes,
                cores_per_node=cores_per_node,
                chunk_size=chunk,
                n_jobs=n_jobs,
                waves=waves,
                work_per_replicate_s=round(per_rep, 3),
                work_fixed_per_job_s=round(fixed, 2),
                overhead_per_job_s=round(overhead, 1),
                wall_h=round(wall / 3600, 3),
                core_h=round(n_jobs * (overhead + fixed + per_rep * chunk) / 3600, 2),
            )
        )
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in row.items()})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs=2, default=[4, 32], help="replicate counts")
    parser.add_argument(
        "--chunk-sizes", type=int, nargs=2, default=[2, 8], help="replicates per job at each size"
    )
    parser.add_argument("--target", type=int, default=10_000, help="replicates to extrapolate to")
    parser.add_argument("--nodes", type=int, nargs="+", default=[1, 4, 16, 64])
    parser.add_argument("--cores-per-node", type=int, default=32)
    parser.add_argument(
        "--max-chunks",
        type=int,
        default=100,
        help="the study's max_chunks (jobs per method setting)",
    )
    parser.add_argument("--work", type=Path, default=Path("/tmp/fakirplane-slurm-scale"))
    parser.add_argument("--state", default="/tmp/fakirplane-slurm-scale-state")
    parser.add_argument("--out", type=Path, default=REPO / "results/benchmarks/slurm_scale.csv")
    parser.add_argument("--limit-s", type=int, default=1800, help="kill a run after this")
    args = parser.parse_args()

    started_here = ensure_cluster(args.state)
    try:
        summaries, jobs = [], []
        for n, chunk in zip(args.sizes, args.chunk_sizes, strict=True):
            summary, job_rows = measure(args.work, n, chunk, args.limit_s)
            summaries.append(summary)
            jobs += [dict(n_replicates=n, **j) for j in job_rows]
    finally:
        if started_here:
            subprocess.run(
                ["bash", str(CI_SLURM / "stop.sh")], env={**os.environ, "STATE": args.state}
            )
    projection = extrapolate(
        summaries, args.target, args.nodes, args.cores_per_node, args.max_chunks
    )

    write_csv(args.out, summaries)
    write_csv(args.out.with_name(args.out.stem + "_jobs.csv"), jobs)
    write_csv(args.out.with_name(args.out.stem + "_extrapolation.csv"), projection)
    for rows in (summaries, jobs, projection):
        print("\t".join(rows[0]))
        for row in rows:
            print("\t".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in row.values()))
        print()
    print(f"written: {args.out} (+ _jobs, _extrapolation)")


if __name__ == "__main__":
    main()
