"""Wall time of SUMO alone versus SumoBackend with a per-step ego control loop (a plain script, not a timed
test).

Both run the generated arlington network and background traffic (seed 42) for ``--end-s`` simulated seconds at
0.1 s steps: first the ``sumo`` program on its own (same options as the backend, the ego driven by SUMO), then
:class:`~ecodrive.sim.sumo.SumoBackend` (libsumo in this process) with a simple ecodrive-side loop at every
step: ``read()`` (ego, lead, neighbours, signals), a speed decision, ``apply()``, ``advance()``. The network
and demand are built once before timing. Run: ``.venv/bin/python benchmarks/bench_sumo_alone.py [--end-s 1000]
[--repeat 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.backend import EgoControl, EgoView, RunSpec
from ecodrive.sim.sumo import SumoBackend
from ecodrive.vehicle.params import get_preset


def simple_control(view: EgoView, limit_mps: float) -> EgoControl:
    """Speed limit, a 2 s gap to the lead and a stop before red or yellow lights (a stand-in for the
    controller)."""
    target = min(limit_mps, view.speed_mps + 0.15)
    if view.lead is not None:
        target = min(target, max(0.0, (view.lead.gap_m - 5.0) / 2.0))
    if view.signals and view.signals[0].state != "G" and view.signals[0].distance_m < 80.0:
        target = min(target, max(0.0, (view.signals[0].distance_m - 2.0) / 3.0))
    return EgoControl(speed_mps=max(0.0, min(target, view.speed_mps + 0.3)), accel_mps2=0.0)


def run_sumo_alone(args: list[str], end_s: float) -> float:
    """Wall time of the ``sumo`` program over the run [s]."""
    t0 = time.perf_counter()
    subprocess.run([*args, "--end", f"{end_s:g}"], check=True, capture_output=True)
    return time.perf_counter() - t0


def run_backend(spec: RunSpec, end_s: float) -> tuple[float, int, int]:
    """Wall time of SumoBackend with the control loop [s], the vehicles that entered and the steps."""
    route = spec.route
    backend = SumoBackend()
    t0 = time.perf_counter()
    backend.start(spec)
    steps = 0
    try:
        while True:
            view = backend.read()
            if view.t_s >= end_s - 1e-9:
                break
            if view.entered and not view.arrived:
                backend.apply(simple_control(view, float(route.speed_limit_mps(view.s_m))))
            backend.advance()
            steps += 1
        n = len(backend.departures())
    finally:
        backend.close()
    return time.perf_counter() - t0, n, steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--end-s", type=float, default=1000.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each (the median is printed)")
    opts = parser.parse_args()
    sc = load_scenario("arlington")
    with tempfile.TemporaryDirectory(prefix="ecodrive-bench-") as work:
        base = {
            "scenario": sc,
            "route": Route.from_scenario(sc),
            "vehicle": get_preset("midsize_sedan"),
            "seed": 42,
        }
        common = {**base, "with_traffic": True, "work_dir": Path(work), "max_time_s": opts.end_s}
        alone_spec = RunSpec(**common, ego_driver="sumo")
        backend_spec = RunSpec(**common, ego_driver="ecodrive")
        _net, args = SumoBackend().command(alone_spec)  # builds the network and demand (not timed)
        SumoBackend().command(backend_spec)
        alone = [run_sumo_alone(args, opts.end_s) for _ in range(opts.repeat)]
        loops = [run_backend(backend_spec, opts.end_s) for _ in range(opts.repeat)]
    t_alone = statistics.median(alone)
    t_loop = statistics.median(t for t, _n, _s in loops)
    _t, vehicles, steps = loops[0]
    runs_alone = ", ".join(f"{t:.2f}" for t in alone)
    runs_loop = ", ".join(f"{t:.2f}" for t, _n, _s in loops)
    print(f"arlington, seed 42, {opts.end_s:g} s at 0.1 s ({steps} steps), {vehicles} background vehicles")
    print(f"sumo alone (binary):               {t_alone:6.2f} s   runs: {runs_alone}")
    print(f"SumoBackend + per-step ego loop:   {t_loop:6.2f} s   runs: {runs_loop}")
    print(f"ratio backend / sumo alone:        {t_loop / t_alone:6.2f}")


if __name__ == "__main__":
    main()
