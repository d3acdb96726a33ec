"""Throughput of a Monte Carlo sweep of SUMO runs with traffic, on one and on two local worker processes.

A sweep of one case (default ``acc``, the paper's case 3) over ``--seeds`` traffic seeds on arlington, run with
:func:`ecodrive.experiments.sweep.run_sweep` into a fresh folder, once with ``workers=1`` and once with
``workers=2`` (alternating which goes first when repeated). Before the timed sweeps an untimed sweep of the same
runs builds the SUMO network, writes the seeds' demand files and loads numba's cache, so that both timed sweeps
find the same warm caches. A sweep's time is the wall time of ``run_sweep`` (planning, every run in its own
spawned process, ``runs.csv``, ``stats.csv`` and the figure). The 1-minute load average is printed before each
sweep: on a shared machine the best of the repeats is the figure least disturbed by other jobs. A plain script,
not a timed test:

    .venv/bin/python benchmarks/bench_sweep.py [--case acc] [--seeds 8] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import pandas as pd

from ecodrive.experiments.sweep import SweepSpec, run_sweep
from ecodrive.scenario import load_scenario


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _sweep(spec: SweepSpec, root: Path, name: str, workers: int) -> tuple[float, float]:
    """Wall time of a sweep [s] and the median wall time of one run inside its worker [s]."""
    out = root / name
    t0 = time.perf_counter()
    result = run_sweep(spec, out, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    if result.n_failed:
        raise SystemExit(f"{result.n_failed} runs failed: {[f.error for f in result.failures]}")
    per_run = float(pd.read_csv(result.runs_csv)["wall_time_s"].median())
    return wall, per_run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="acc", help="case of every run (a case with traffic)")
    parser.add_argument("--seeds", type=int, default=8, help="runs per sweep (one per seed)")
    parser.add_argument("--seed0", type=int, default=100, help="first seed")
    parser.add_argument(
        "--repeat", type=int, default=1, help="timed sweeps per worker count (medians printed)"
    )
    opts = parser.parse_args()
    spec = SweepSpec(
        load_scenario("arlington"),
        (opts.case,),
        tuple(range(opts.seed0, opts.seed0 + opts.seeds)),
        backend="sumo",
    )
    print(
        f"machine: nproc {os.cpu_count()}, {_cpu_model()}, Python {platform.python_version()}; "
        f"load average {os.getloadavg()[0]:.2f} at start"
    )
    times: dict[int, list[float]] = {1: [], 2: []}
    per_run: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="ecodrive-bench-sweep-") as tmp:
        root = Path(tmp)
        warm, _ = _sweep(spec, root, "warm-up", 2)
        print(f"warm-up sweep ({opts.seeds} runs, 2 workers, untimed): {warm:.1f} s")
        for r in range(opts.repeat):
            for workers in (1, 2) if r % 2 == 0 else (2, 1):
                load = os.getloadavg()[0]
                wall, run_s = _sweep(spec, root, f"w{workers}-{r}", workers)
                times[workers].append(wall)
                per_run[workers].append(run_s)
                print(
                    f"  {workers} worker(s): {wall:.1f} s, {60 * opts.seeds / wall:.1f} runs/min "
                    f"(median run {run_s:.2f} s in its worker; load average {load:.2f} before)"
                )
    print(
        f"sweep of {opts.seeds} SUMO runs ({opts.case} with traffic, arlington), best / median of {opts.repeat}:"
    )
    for workers in (1, 2):
        best, med = min(times[workers]), statistics.median(times[workers])
        print(
            f"  {workers} worker(s): {best:.1f} / {med:.1f} s = {60 * opts.seeds / best:.1f} / "
            f"{60 * opts.seeds / med:.1f} runs/min"
        )
    ratio_best = min(times[1]) / min(times[2])
    ratio_med = statistics.median(times[1]) / statistics.median(times[2])
    print(f"  ratio 2 workers / 1 worker: {ratio_best:.2f} best, {ratio_med:.2f} median (goal >= 1.8)")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
