"""Pipeline speed, measured as a user gets it: on a fresh `git clone` of HEAD, 2 cores.

Times, as medians of several runs (each figure against its target):

- `snakemake` on the fresh clone, manuscript PDF included (the README's first command);
- a clean build without the PDF, a no-op rerun, the rerun after one dataset is added (a new
  grain size on the plane without nails), and `results/figures/fig4.pdf` alone from clean;
- a one-process script doing the same fits and collapse (written here, run in the same
  session), and the clean build's ratio to it;
- the set-up: `make .venv/.installed` on a fresh clone with uv (the default) and with pip
  (INSTALLER=pip), and `make paper` on a fresh clone, the environment included, with its CPU
  seconds (make and every process it ran) and those its jobs' benchmark files record (the fits
  jobs' and all jobs' sums): figures that the load of a shared machine disturbs less than wall
  time. The installers' download caches are as
  this machine has them (warm after a first run): the times are those of installing, not of
  downloading.

Snakemake runs here as `make paper` runs it, with Python's bytecode cache on
(``PYTHONDONTWRITEBYTECODE`` unset: the Makefile's paper target).

Usage (from the repository root; commit first, the clone is of HEAD):
    .venv/bin/python benchmarks/pipeline_speed.py [--repeats 3] [--only build|setup]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
TARGETS_S = {
    "fresh clone, PDF included": 60.0,
    "clean build, no PDF": 12.0,
    "no-op rerun": 2.0,
    "one dataset added": 5.0,
    "fig4.pdf alone, from clean": 6.0,
}
RATIO_TARGET = 15.0
SETUP_TARGETS_S = {
    "environment, uv": None,
    "environment, pip": None,
    "make paper, fresh clone": 45.0,
}
CLEAN = ("results/series", "results/tables", "results/figures", "results/tex", "results/forest")
NO_PDF = ("--config", "manuscript=false")
# As `make paper` (Makefile): the bytecode cache on, else every job compiles its imports anew.
BYTECODE = {"PYTHONDONTWRITEBYTECODE": ""}

# The same analysis in one process: load the 21 logs, thickness, the two-stage fits with the
# configured interval method, the collapse. It prints the seconds of the work itself.
ONE_PROCESS_SCRIPT = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from fakirplane import analysis
    from fakirplane.io.logs import discover, load_dataset
    from fakirplane.resources import safe_load
    from fakirplane.science.thickness.weighings import thickness_points

    started = time.perf_counter()
    config = safe_load(Path("config/config.yaml").read_text(encoding="utf-8"))
    catalog = discover(config["raw_data"])
    points = {d: thickness_points(load_dataset(e.folder)) for d, e in catalog.entries.items()}
    fits, summary = analysis.two_stage(
        catalog,
        points,
        alpha=config["collapse"]["alpha"],
        alpha_sd=config["collapse"]["alpha_sd"],
        law=config["law"],
        **analysis.fit_options(config["uncertainty"]),
    )
    print(f"slope {summary['slope']:.4f} work {time.perf_counter() - started:.3f}")
    """
)


def run(work: Path, *args: str) -> tuple[float, str]:
    """Wall seconds of one snakemake call in ``work`` (fails loudly)."""
    env = {**os.environ, "PYTHONPATH": str(work / "src"), "SOURCE_DATE_EPOCH": "0", **BYTECODE}
    start = time.perf_counter()
    proc = subprocess.run(
        [SNAKEMAKE, "--cores", "2", *args], cwd=work, capture_output=True, text=True, env=env
    )
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"snakemake {' '.join(args)} failed in {work}:\n{proc.stderr[-3000:]}")
    return elapsed, proc.stdout + proc.stderr


def fresh_clone(dest: Path) -> Path:
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(dest)], check=True)
    return dest


def clean(work: Path) -> None:
    for name in (*CLEAN, "logs", ".snakemake"):
        shutil.rmtree(work / name, ignore_errors=True)
    for file in (work / "results").glob("*.*"):
        file.unlink()


def job_counts(log: str) -> dict[str, int]:
    """The jobs that ran, by rule (a job skipped after the collapse checkpoint is not counted)."""
    counts: dict[str, int] = {}
    for match in re.finditer(r"^\s*(?:local)?(?:rule|checkpoint) (\w+):$", log, re.MULTILINE):
        counts[match.group(1)] = counts.get(match.group(1), 0) + 1
    return counts


def add_dataset(work: Path) -> str:
    """Write one new bench dataset (a grain size not in the bundled set, no nails)."""
    code = textwrap.dedent(
        """
        import sys
        from pathlib import Path
        from fakirplane import bench
        from fakirplane.resources import safe_load
        work = Path(sys.argv[1])
        paper = safe_load((work / "config/bench/paper.yaml").read_text())
        grain = {
            "grain_diameter_mm": 0.6,
            "start": {"theta1_deg": 24.0, "theta2_deg": 50.0, "lambda_mm": 0.6},
            "stop": {"theta1_deg": 22.0, "theta2_deg": 49.0, "lambda_mm": 0.6},
        }
        config = {"seed": 11, "defaults": paper["defaults"], "grains": [grain],
                  "planes": {"bottom": {"nail_diameter_mm": None, "nail_spacing_mm": None}}}
        ((dataset_id, params, seed),) = bench.expand_config(config)
        bench.write_dataset(work / "raw_data" / dataset_id, *bench.simulate_dataset(params, seed))
        print(dataset_id)
        """
    )
    env = {**os.environ, "PYTHONPATH": str(work / "src")}
    out = subprocess.run(
        [sys.executable, "-c", code, str(work)], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


def one_process(work: Path) -> tuple[float, float]:
    """(wall seconds of the script as a process, seconds of its work after the imports)."""
    env = {**os.environ, "PYTHONPATH": str(work / "src"), **BYTECODE}
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", ONE_PROCESS_SCRIPT],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    wall = time.perf_counter() - start
    return wall, float(out.stdout.split()[-1])


def make(work: Path, *args: str) -> tuple[float, str, float]:
    """Wall seconds, output and CPU seconds (user and system, of make and every process it ran)
    of one `make` call in ``work``, outside this environment."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["SOURCE_DATE_EPOCH"] = "0"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(["make", *args], cwd=work, capture_output=True, text=True, env=env)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        sys.exit(f"make {' '.join(args)} failed in {work}:\n{proc.stderr[-3000:]}")
    return elapsed, proc.stdout + proc.stderr, cpu


def benchmark_cpu_s(work: Path) -> tuple[float, float]:
    """The CPU seconds (column cpu_time) of a build's benchmark files: the fits jobs' sum and
    every job's.  Snakemake samples a job's CPU (every 0.5 s for 15 s, then every 30 s), so a
    job's last stretch can be missing; short jobs, as these, are nearly whole."""
    sums = {"fits": 0.0, "all": 0.0}
    for path in sorted((work / "logs" / "benchmarks").rglob("*.tsv")):
        header, *rows = path.read_text(encoding="utf-8").splitlines()
        column = header.split("\t").index("cpu_time")
        cpu = sum(float(row.split("\t")[column]) for row in rows if row.split("\t")[column] != "NA")
        sums["all"] += cpu
        if path.parent.name == "series":
            sums["fits"] += cpu
    return sums["fits"], sums["all"]


def setup_times(tmp: Path, repeats: int) -> tuple[dict[str, list[float]], list[int]]:
    """The set-up's times on fresh clones (module doc), the lines `make paper` printed and the
    CPU seconds of its jobs (``benchmark_cpu_s``)."""
    times: dict[str, list[float]] = {name: [] for name in SETUP_TARGETS_S}
    times |= {"make paper's CPU": [], "fits jobs' CPU, summed": [], "all jobs' CPU, summed": []}
    printed = []
    for i in range(repeats):
        for installer in ("uv", "pip"):
            work = fresh_clone(tmp / f"setup-{installer}{i}")
            seconds, _, _ = make(work, ".venv/.installed", f"INSTALLER={installer}")
            times[f"environment, {installer}"].append(seconds)
            shutil.rmtree(work)
        work = fresh_clone(tmp / f"paper{i}")
        seconds, output, cpu = make(work, "paper")
        times["make paper, fresh clone"].append(seconds)
        times["make paper's CPU"].append(cpu)
        fits_cpu, all_cpu = benchmark_cpu_s(work)
        times["fits jobs' CPU, summed"].append(fits_cpu)
        times["all jobs' CPU, summed"].append(all_cpu)
        printed.append(len(output.splitlines()))
        shutil.rmtree(work)
    return times, printed


def line(name: str, values: list[float], target: float | None) -> str:
    med = statistics.median(values)
    text = f"{name:<30} median {med:6.2f} s  (min {min(values):6.2f}, max {max(values):6.2f})"
    if target is not None:
        text += f"  target <= {target:g} s: {'met' if med <= target else 'MISSED'}"
    return text


def build_times(tmp: Path, repeats: int):
    """The build's times on fresh clones (module doc), the one-process script's, the jobs run."""
    times: dict[str, list[float]] = {name: [] for name in TARGETS_S}
    script_wall, script_work = [], []
    jobs: dict[str, dict[str, int]] = {}
    for i in range(repeats):
        work = fresh_clone(tmp / f"clone{i}")
        seconds, log = run(work)
        times["fresh clone, PDF included"].append(seconds)
        jobs["fresh clone"] = job_counts(log)
        clean(work)
        seconds, log = run(work, *NO_PDF)
        times["clean build, no PDF"].append(seconds)
        jobs["clean build"] = job_counts(log)
        times["no-op rerun"].append(run(work, *NO_PDF)[0])
        added = add_dataset(work)
        seconds, log = run(work, *NO_PDF)
        times["one dataset added"].append(seconds)
        jobs[f"after adding {added}"] = job_counts(log)
        shutil.rmtree(work / "raw_data" / added)
        clean(work)
        seconds, log = run(work, "results/figures/fig4.pdf")
        times["fig4.pdf alone, from clean"].append(seconds)
        jobs["fig4.pdf"] = job_counts(log)
        wall, work_s = one_process(work)
        script_wall.append(wall)
        script_work.append(work_s)
        shutil.rmtree(work)
    return times, script_wall, script_work, jobs


def print_build(times, script_wall, script_work, jobs) -> None:
    for name, target in TARGETS_S.items():
        print(line(name, times[name], target))
    print(line("one-process script (process)", script_wall, None))
    print(line("one-process script (work)", script_work, None))
    clean_s = statistics.median(times["clean build, no PDF"])
    for label, base in (("process", script_wall), ("work", script_work)):
        ratio = clean_s / statistics.median(base)
        verdict = "met" if ratio <= RATIO_TARGET else "MISSED"
        print(
            f"clean build / one-process script ({label}): {ratio:.1f}x  "
            f"target <= {RATIO_TARGET:g}x: {verdict}"
        )
    for name, counts in jobs.items():
        print(f"jobs run, {name}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--only", choices=("build", "setup"), help="run one of the two parts")
    args = parser.parse_args()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        build = build_times(Path(tmp), args.repeats) if args.only != "setup" else None
        setup = setup_times(Path(tmp), args.repeats) if args.only != "build" else None
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}")
    print(f"load average before the runs: {' '.join(f'{x:.2f}' for x in load_before)}")
    print(f"load average after the runs: {' '.join(f'{x:.2f}' for x in load)}")
    print(f"{args.repeats} repeats, medians; clean builds start without results/ or .snakemake/")
    if build is not None:
        print_build(*build)
    if setup is not None:
        times, printed = setup
        for name, target in SETUP_TARGETS_S.items():
            print(line(name, times[name], target))
        for name in ("make paper's CPU", "fits jobs' CPU, summed", "all jobs' CPU, summed"):
            print(line(name, times[name], None).replace(" s ", " core-s ", 1))
        print(f"lines printed by make paper on a fresh clone: {printed}")


if __name__ == "__main__":
    main()
