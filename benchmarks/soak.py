"""Soak: the cases with traffic over arterial demand, erratic-driver share and seeds, each run in its own process.

Every run must finish with 0 collisions, 0 red-light and 0 STOP-sign violations; comfort is reported (share of
time with |a| > 2 m/s^2, 95th-percentile and largest jerk). The full soak (the default) is 4 cases (acc, cacc,
eco-cacc, eco-cacc-lc) x 4 demands (300, 600, 900, 1,200 veh/h) x 3 erratic shares (0, 0.25, 0.5) x 5 seeds =
240 SUMO runs, about 20 min on 2 cores. It writes ``OUT/soak.csv`` (one row per run) and ``OUT/soak.md`` (tables
by demand and erratic share, and by case); the results are recorded in ``docs/reliability.md``.

Usage::

    .venv/bin/python benchmarks/soak.py --out out/soak            # the full soak
    .venv/bin/python benchmarks/soak.py --out out/soak --seeds 1 --demands 300,1200 --erratic 0,0.5

Exit code 0 when every run completed without a collision or a violation, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ecodrive.errors import EcodriveError
from ecodrive.experiments.faults import (
    SOAK_CASES,
    SOAK_DEMANDS_VEH_PER_HOUR,
    SOAK_ERRATIC_SHARES,
    all_clean,
    plan_soak_runs,
    progress_printer,
    run_tasks,
    summary_line,
    totals,
    write_results,
)
from ecodrive.scenario import load_scenario


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the soak and write its CSV and tables."""
    ap = argparse.ArgumentParser(prog="benchmarks/soak.py", description=__doc__.split("\n")[0])
    ap.add_argument("scenario", nargs="?", default="arlington", help="built-in scenario name or TOML path")
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--cases", default=",".join(SOAK_CASES), help="comma-separated cases")
    ap.add_argument("--demands", type=_floats, default=SOAK_DEMANDS_VEH_PER_HOUR, help="veh/h levels")
    ap.add_argument("--erratic", type=_floats, default=SOAK_ERRATIC_SHARES, help="erratic-share levels")
    ap.add_argument("--seeds", type=int, default=5, help="number of seeds, 1..N (default 5)")
    ap.add_argument("--condition", default="nominal", help="fault condition (default nominal)")
    ap.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
        tasks = plan_soak_runs(
            sc, args.cases.split(","), args.demands, args.erratic, range(1, args.seeds + 1), args.condition
        )
        t0 = time.perf_counter()
        rows = run_tasks(tasks, args.workers, progress_printer(len(tasks)))
        wall_s = time.perf_counter() - t0
        csv_path, md_path = write_results(
            rows,
            args.out,
            "soak",
            (
                ("By demand and erratic share", ("demand_veh_per_hour", "erratic_share")),
                ("By case", ("case",)),
            ),
            title=f"Soak on {sc.name} ({len(rows)} runs, {wall_s:.0f} s on {args.workers} workers)",
        )
    except EcodriveError as exc:
        print(f"soak: error: {exc}", file=sys.stderr)
        return exc.exit_code
    t = totals(rows)
    print(summary_line(t, wall_s, csv_path, md_path))
    return 0 if all_clean(t) else 1


if __name__ == "__main__":
    sys.exit(main())
