"""Wall time of a full ecodrive co-simulation with traffic against SUMO alone on the same network and demand.

The co-simulation is ``run_case(arlington, acc)`` through SUMO (libsumo), with ecodrive's high-level controller,
vehicle dynamics, V2X layer and trace at every 0.1 s step. SUMO alone is the ``sumo`` program with the same
network, demand and options (the ego driven by SUMO's own driver) up to the same simulated end time. Both are
measured in the same run of this script, after a warm-up run that builds the caches. A plain script, not a timed
test: ``.venv/bin/python benchmarks/bench_cosim.py [--repeat 3] [--case acc] [--split]``.

``--split`` also times SUMO's own stepping inside the co-simulation (a timer around ``libsumo.simulationStep``,
about 0.3 us a step) and prints the rest: ecodrive's share (backend reads, V2X, controller, dynamics, trace).
``--floor`` also runs SUMO alone in this process: libsumo with the binary's command line, stepped to the same end
time with no other call (the least an in-process co-simulation can cost).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from ecodrive.cases import get_case
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.backend import RunSpec
from ecodrive.sim.runner import run_case
from ecodrive.sim.sumo import SumoBackend
from ecodrive.vehicle.params import get_preset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each (the median is printed)")
    parser.add_argument("--case", default="acc", help="case to co-simulate")
    parser.add_argument(
        "--split", action="store_true", help="also time libsumo.simulationStep (SUMO's share)"
    )
    parser.add_argument(
        "--floor", action="store_true", help="also time libsumo stepping alone (no TraCI calls)"
    )
    opts = parser.parse_args()
    stepping = [0.0]
    if opts.split:
        import libsumo

        step = libsumo.simulationStep

        def timed_step(*args: float) -> None:
            t0 = time.perf_counter()
            step(*args)
            stepping[0] += time.perf_counter() - t0

        libsumo.simulationStep = timed_step
    sc = load_scenario("arlington")
    case = get_case(opts.case)
    with tempfile.TemporaryDirectory(prefix="ecodrive-bench-") as work:
        work_dir = Path(work)
        warm = run_case(sc, case, backend="sumo", work_dir=work_dir)
        end_s = float(warm.trace.rows[-1]["t_s"])
        cosim = []
        in_sumo = []
        for _ in range(opts.repeat):
            stepping[0] = 0.0
            t0 = time.perf_counter()
            run_case(sc, case, backend="sumo", work_dir=work_dir)
            cosim.append(time.perf_counter() - t0)
            in_sumo.append(stepping[0])
        spec = RunSpec(
            scenario=sc,
            route=Route.from_scenario(sc),
            vehicle=get_preset("midsize_sedan"),
            seed=sc.traffic.seed if sc.traffic else 42,
            with_traffic=True,
            ego_driver="sumo",
            work_dir=work_dir,
            max_time_s=end_s,
        )
        _net, args = SumoBackend().command(spec)
        alone = []
        for _ in range(opts.repeat):
            t0 = time.perf_counter()
            subprocess.run([*args, "--end", f"{end_s:g}"], check=True, capture_output=True)
            alone.append(time.perf_counter() - t0)
        in_process = [_libsumo_alone(args, end_s) for _ in range(opts.repeat)] if opts.floor else []
    t_c, t_a = statistics.median(cosim), statistics.median(alone)
    print(f"arlington with traffic, case {case.name}, simulated 0-{end_s:.0f} s at 0.1 s")
    print(f"ecodrive co-simulation (run_case):  {t_c:6.2f} s   runs: {', '.join(f'{t:.2f}' for t in cosim)}")
    print(f"sumo alone (binary), same end time: {t_a:6.2f} s   runs: {', '.join(f'{t:.2f}' for t in alone)}")
    print(f"ratio co-simulation / sumo alone:   {t_c / t_a:6.2f}")
    if in_process:
        t_l = statistics.median(in_process)
        runs = ", ".join(f"{t:.2f}" for t in in_process)
        print(
            f"libsumo stepping alone, in-process: {t_l:6.2f} s   runs: {runs}   ({t_l / t_a:.2f} x sumo alone)"
        )
    if opts.split:
        t_s = statistics.median(in_sumo)
        rest = statistics.median(c - s for c, s in zip(cosim, in_sumo, strict=True))
        print(f"  of which libsumo.simulationStep:  {t_s:6.2f} s   ({t_s / t_a:.2f} x sumo alone)")
        print(f"  of which the rest (ecodrive):     {rest:6.2f} s")


def _libsumo_alone(args: list[str], end_s: float) -> float:
    """Wall time of libsumo started with the binary's command line and stepped to ``end_s`` [s]."""
    import libsumo

    t0 = time.perf_counter()
    libsumo.start(args)
    try:
        while libsumo.simulation.getTime() < end_s - 1e-9:
            libsumo.simulation.step()
    finally:
        libsumo.close()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
