"""Why CACC does not beat ACC on SUMO traffic: the same paired comparison under three conditions.

1. ``paper``: the study's cases 3 (ACC) and 4 (CACC, the paper's unfiltered feed-forward of the lead's V2V
   acceleration) on the scenario's traffic.
2. ``ff-filter``: CACC with the feed-forward filter 1 / (1 + h s) of Naus et al. (2010) / Ploeg et al. (2011)
   (``CaccParams(feedforward_lag_s=h, feedforward_gain=1)``), same traffic.
3. ``no-dawdling``: the paper's CACC, with SUMO's Krauss dawdling of the normal drivers turned off
   (``DemandOptions(normal_sigma=0)``; erratic drivers unchanged), ACC on the same traffic.

Each run in its own process (libsumo holds one simulation per process). Prints, per condition, the mean fuel of
both cases and the paired reduction of CACC against ACC with its 95 % confidence interval (Student t).

    .venv/bin/python scripts/cacc_diagnostics.py --seeds 6 [--seed0 42] [--workers 2]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
from concurrent.futures import ProcessPoolExecutor

from ecodrive.defaults import DEFAULT_SEED
from ecodrive.report.stats import mean_ci

CONDITIONS = ("paper", "ff-filter", "no-dawdling")


def one_run(job: tuple[str, str, int]) -> tuple[str, str, int, float, float]:
    """(condition, case, seed) -> (condition, case, seed, fuel [g], fuel HBEFA4 [g])."""
    condition, case_name, seed = job
    from ecodrive.cases import get_case
    from ecodrive.control.modes.cacc import CaccParams
    from ecodrive.control.modes.registry import ModeSettings
    from ecodrive.scenario import load_scenario
    from ecodrive.sim.runner import run_case
    from ecodrive.sim.sumo import SumoBackend
    from ecodrive.sim.sumo.demand import DemandOptions

    settings = ModeSettings()
    if condition == "ff-filter":
        h = CaccParams().time_gap_s
        settings = ModeSettings(cacc=CaccParams(feedforward_lag_s=h, feedforward_gain=1.0))
    options = DemandOptions(normal_sigma=0.0) if condition == "no-dawdling" else DemandOptions()
    result = run_case(
        load_scenario("arlington"),
        get_case(case_name),
        backend=SumoBackend(demand_options=options),
        seed=seed,
        mode_settings=settings,
    )
    return condition, case_name, seed, float(result.summary["fuel_g"]), float(result.summary["fuel_g_hbefa"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="number of traffic seeds")
    parser.add_argument("--seed0", type=int, default=DEFAULT_SEED, help="first seed")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    opts = parser.parse_args()
    seeds = range(opts.seed0, opts.seed0 + opts.seeds)
    jobs = [(c, case, s) for c in CONDITIONS for s in seeds for case in ("acc", "cacc")]
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(opts.workers, mp_context=ctx, max_tasks_per_child=1) as pool:
        results = list(pool.map(one_run, jobs))
    fuel = {(c, case, s): (f, fh) for c, case, s, f, fh in results}
    print(
        f"arlington, seeds {seeds.start}-{seeds.stop - 1}: CACC against ACC (positive = CACC uses less fuel)"
    )
    for c in CONDITIONS:
        for k, label in ((0, "eq. 16"), (1, "HBEFA4")):
            red = [
                100.0 * (fuel[c, "acc", s][k] - fuel[c, "cacc", s][k]) / fuel[c, "acc", s][k] for s in seeds
            ]
            ci = mean_ci(red)
            acc = statistics.fmean(fuel[c, "acc", s][k] for s in seeds)
            cacc = statistics.fmean(fuel[c, "cacc", s][k] for s in seeds)
            print(
                f"  {c:12s} {label}: ACC {acc:7.2f} g  CACC {cacc:7.2f} g  "
                f"CACC vs ACC {ci.mean:+6.2f} % [{ci.low:+6.2f}, {ci.high:+6.2f}]"
            )


if __name__ == "__main__":
    main()
