"""Benchmark of the Eco-Cruise DP kernel on the arlington scenario (a plain script, not a timed test).

Run: ``.venv/bin/python benchmarks/bench_dp.py [--repeat 20]``. The process is pinned to one CPU; the first
solve (numba compilation or cache load) is not timed. Figures are recorded in docs/performance.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time

import numpy as np

from ecodrive.optimize import DPConfig, build_problem, solve_dp, solve_eco_cruise
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.vehicle.fuel import get_fuel_model
from ecodrive.vehicle.params import get_preset


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (Linux), else the platform's processor string."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def timed(fn, repeat: int) -> list[float]:
    """Wall-clock times of ``repeat`` calls [s]."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="timed runs per configuration")
    parser.add_argument("--fuel-model", default="paper", help="fuel model used as the cost")
    args = parser.parse_args()

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(f"machine: nproc {os.cpu_count()}, CPU {cpu_model()}, python {platform.python_version()}")
    route = Route.from_scenario(load_scenario("arlington"))
    car = get_preset("midsize_sedan")
    fuel = get_fuel_model(args.fuel_model, car)
    n_sig, n_stop = len(route.signals), len(route.stop_signs)
    print(f"arlington: {route.length_m:.0f} m, stops at {n_sig} signals and {n_stop} STOP sign")
    for cfg in (DPConfig(ds_m=1.0, dv_mps=0.05), DPConfig()):
        problem = build_problem(route, car, fuel, cfg, stop_at_signals=True, stop_at_stop_signs=True)
        sol = solve_dp(problem.dp_problem, cfg.time_weight_g_per_s)  # compile or load from the cache
        kernel = timed(lambda p=problem, c=cfg: solve_dp(p.dp_problem, c.time_weight_g_per_s), args.repeat)
        full = timed(
            lambda c=cfg: solve_eco_cruise(
                route, car, fuel, c, stop_at_signals=True, stop_at_stop_signs=True
            ),
            args.repeat,
        )
        best, med = min(kernel), statistics.median(kernel)
        dpp = problem.dp_problem
        print(
            f"ds {cfg.ds_m:g} m, dv {cfg.dv_mps:g} m/s: {dpp.n_stages} stages x {dpp.n_speeds} speeds, "
            f"{sol.transitions_visited:,} transitions visited, {sol.cost_evaluations:,} fuel-model calls"
        )
        print(
            f"  kernel (backward recursion + recovery): min {best * 1e3:.1f} ms, median {med * 1e3:.1f} ms, "
            f"{sol.transitions_visited / best / 1e6:.0f} M transitions/s (at the min)"
        )
        print(
            f"  solve_eco_cruise (setup + kernel + profile): min {min(full) * 1e3:.1f} ms, "
            f"median {statistics.median(full) * 1e3:.1f} ms"
        )
        # Consecutive stages with grades differing by 2e-12 rad: no reuse of transition costs across stages,
        # i.e. one fuel-model call per admissible transition of every stage (as on a route with per-stage
        # grades).
        wiggle = 1e-12 * (-1.0) ** np.arange(dpp.n_stages)
        distinct = dataclasses.replace(dpp, grade_rad=dpp.grade_rad + wiggle)
        sol_d = solve_dp(distinct, cfg.time_weight_g_per_s)
        no_reuse = timed(
            lambda d=distinct, c=cfg: solve_dp(d, c.time_weight_g_per_s), max(3, args.repeat // 4)
        )
        print(
            f"  kernel without cost reuse: min {min(no_reuse) * 1e3:.1f} ms, "
            f"{sol_d.cost_evaluations:,} fuel-model calls, "
            f"{sol_d.transitions_visited / min(no_reuse) / 1e6:.0f} M transitions/s; "
            f"optimum {sol_d.cost:.6f} g vs {sol.cost:.6f} g"
        )


if __name__ == "__main__":
    main()
