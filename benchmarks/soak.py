"""Soak: the cases with traffic over arterial demand, erratic-driver share and seeds, each run in its own process.

The runs are the experiment engine's tasks (``ecodrive.experiments.faults.plan_soak_runs``); each finished run is
appended to ``OUT/soak.csv`` at once, and a level outside the scenario schema's bounds is refused before any run.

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
from collections.abc import Sequence
from pathlib import Path

from ecodrive.errors import OneLineParser, UsageError, run_command
from ecodrive.experiments.fault_tables import all_clean, totals
from ecodrive.experiments.faults import (
    SOAK_CASES,
    SOAK_DEMANDS_VEH_PER_HOUR,
    SOAK_ERRATIC_SHARES,
    plan_soak_runs,
    run_batch,
)
from ecodrive.scenario import load_scenario


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None


def soak_command(args: argparse.Namespace) -> int:
    """Run the soak through the experiment engine and write its CSV and tables; 1 if a run failed or was unsafe."""
    if args.seeds < 1 or args.workers < 1:
        raise UsageError(f"--seeds and --workers must be >= 1, got {args.seeds} and {args.workers}")
    sc = load_scenario(args.scenario)
    tasks = plan_soak_runs(
        sc, args.cases.split(","), args.demands, args.erratic, range(1, args.seeds + 1), args.condition
    )
    rows, _, _ = run_batch(
        tasks,
        args.out,
        "soak",
        (
            ("By demand and erratic share", ("demand_veh_per_hour", "erratic_share")),
            ("By case", ("case",)),
        ),
        title=f"Soak on {sc.name} ({{runs}} runs, {{wall_s:.0f}} s on {{where}})",
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    return 0 if all_clean(totals(rows)) else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Run the soak and write its CSV and tables (argument errors on one line, exit code 2)."""
    ap = OneLineParser(prog="benchmarks/soak.py", description=__doc__.split("\n")[0])
    ap.add_argument("scenario", nargs="?", default="arlington", help="built-in scenario name or TOML path")
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--cases", default=",".join(SOAK_CASES), help="comma-separated cases")
    ap.add_argument("--demands", type=_floats, default=SOAK_DEMANDS_VEH_PER_HOUR, help="veh/h levels")
    ap.add_argument("--erratic", type=_floats, default=SOAK_ERRATIC_SHARES, help="erratic-share levels")
    ap.add_argument("--seeds", type=int, default=5, help="number of seeds, 1..N (default 5)")
    ap.add_argument("--condition", default="nominal", help="fault condition (default nominal)")
    ap.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on this Dask scheduler")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    ap.set_defaults(func=soak_command)
    return run_command(ap.parse_args(argv), "soak")


if __name__ == "__main__":
    sys.exit(main())
