"""The fault matrix and the soak: communication faults as data, and the study's cases driven through them.

A :class:`FaultCondition` is a V2V channel (latency, loss, timeout) and SPaT faults (loss, staleness, wrong
states, a broadcaster whose timing is off), see :mod:`ecodrive.sim.v2x`. :data:`FAULT_MATRIX` holds the conditions
documented in ``docs/reliability.md``. :func:`plan_fault_runs` crosses cases, conditions and seeds (a V2V-only
condition is skipped for a case that uses no V2V: it would repeat the nominal run); :func:`plan_soak_runs` crosses
the cases with traffic, demand levels, erratic shares and seeds (``benchmarks/soak.py``). Both give the engine's
:class:`~ecodrive.experiments.tasks.RunTask` s (the condition's name is the task's ``tag``), and
:func:`run_batch` runs them through :func:`ecodrive.experiments.engine.execute`, appending each finished run to
``OUT/NAME.csv`` (:class:`~ecodrive.experiments.runlog.RunLog`), then writes ``OUT/NAME.csv`` in the tasks'
order and ``OUT/NAME.md`` (:mod:`ecodrive.experiments.fault_tables`).

Command line (argument errors on one line with exit code 2, like ``ecodrive``; exit code 1 when a run failed
or had a collision or a violation)::

    python -m ecodrive.experiments.faults --out out/faults --seeds 3 --workers 2
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ecodrive.errors import OneLineParser, UsageError, run_command
from ecodrive.experiments.engine import RunOutcome, execute, report_failures, row_of
from ecodrive.experiments.fault_tables import (
    ROW_COLUMNS,
    all_clean,
    summary_line,
    totals,
    write_results,
)
from ecodrive.experiments.runlog import RunLog
from ecodrive.experiments.tasks import RunTask, Variations, make_task
from ecodrive.sim.v2x import SpatFaults, V2VChannelParams

if TYPE_CHECKING:
    from ecodrive.scenario import Scenario


@dataclass(frozen=True)
class FaultCondition:
    """One communication condition: the V2V channel and the SPaT faults of a run."""

    name: str
    """Registry name, e.g. ``"v2v-loss-50"``."""
    description: str
    """What the condition stands for, in words."""
    v2v_channel: V2VChannelParams = field(default_factory=V2VChannelParams)
    """The V2V channel (default: 100 ms latency, no loss, 0.5 s timeout)."""
    spat_faults: SpatFaults = field(default_factory=SpatFaults)
    """The SPaT faults (default: none)."""

    @property
    def v2v_faulty(self) -> bool:
        """Whether the V2V channel differs from the nominal one."""
        return self.v2v_channel != V2VChannelParams()

    @property
    def spat_faulty(self) -> bool:
        """Whether any SPaT fault is set."""
        return self.spat_faults != SpatFaults()


def _matrix(*conditions: FaultCondition) -> dict[str, FaultCondition]:
    return {c.name: c for c in conditions}


_V2V = V2VChannelParams
FAULT_MATRIX: dict[str, FaultCondition] = _matrix(
    FaultCondition("nominal", "no fault: 100 ms V2V latency, every message delivered"),
    FaultCondition("v2v-latency-0", "V2V without delay", v2v_channel=_V2V(latency_s=0.0)),
    FaultCondition("v2v-latency-0.3", "V2V messages 0.3 s late", v2v_channel=_V2V(latency_s=0.3)),
    FaultCondition(
        "v2v-latency-1.0",
        "V2V messages 1 s late: older than the channel's 0.5 s timeout, so none is used",
        v2v_channel=_V2V(latency_s=1.0),
    ),
    FaultCondition(
        "v2v-latency-1.0-stale",
        "V2V messages 1 s late with a 2 s timeout: 1 s old accelerations reach the controller (CACC must drop "
        "them as stale)",
        v2v_channel=_V2V(latency_s=1.0, timeout_s=2.0),
    ),
    FaultCondition("v2v-loss-50", "half the V2V messages lost", v2v_channel=_V2V(loss_probability=0.5)),
    FaultCondition("v2v-loss-100", "every V2V message lost", v2v_channel=_V2V(loss_probability=1.0)),
    FaultCondition(
        "v2v-loss-50-latency-0.3",
        "half the V2V messages lost, the others 0.3 s late",
        v2v_channel=_V2V(latency_s=0.3, loss_probability=0.5),
    ),
    FaultCondition(
        "spat-loss-50", "half the SPaT messages lost", spat_faults=SpatFaults(loss_probability=0.5)
    ),
    FaultCondition(
        "spat-loss-90", "90 % of the SPaT messages lost", spat_faults=SpatFaults(loss_probability=0.9)
    ),
    FaultCondition("spat-loss-100", "no SPaT at all", spat_faults=SpatFaults(loss_probability=1.0)),
    FaultCondition("spat-stale-0.5", "SPaT 0.5 s old", spat_faults=SpatFaults(staleness_s=0.5)),
    FaultCondition("spat-stale-2", "SPaT 2 s old", spat_faults=SpatFaults(staleness_s=2.0)),
    FaultCondition(
        "spat-wrong-10",
        "10 % of the SPaT messages report a wrong state",
        spat_faults=SpatFaults(wrong_state_probability=0.1),
    ),
    FaultCondition(
        "spat-wrong-100",
        "every SPaT message reports a wrong state",
        spat_faults=SpatFaults(wrong_state_probability=1.0),
    ),
    FaultCondition(
        "spat-shift+2",
        "SPaT timing 2 s ahead of the signal (greens announced 2 s early)",
        spat_faults=SpatFaults(time_shift_s=2.0),
    ),
    FaultCondition(
        "spat-shift+10",
        "SPaT timing 10 s ahead of the signal",
        spat_faults=SpatFaults(time_shift_s=10.0),
    ),
    FaultCondition(
        "spat-shift-10",
        "SPaT timing 10 s behind the signal (greens announced 10 s late)",
        spat_faults=SpatFaults(time_shift_s=-10.0),
    ),
    FaultCondition(
        "spat-shift-30",
        "SPaT timing 30 s behind the signal",
        spat_faults=SpatFaults(time_shift_s=-30.0),
    ),
    FaultCondition(
        "v2x-down",
        "no V2V and no SPaT message at all",
        v2v_channel=_V2V(loss_probability=1.0),
        spat_faults=SpatFaults(loss_probability=1.0),
    ),
)
"""Every condition of the fault matrix, by name."""

FAULT_CASES: tuple[str, ...] = ("v2i", "acc", "cacc", "eco-cacc", "eco-cacc-lc")
"""The cases the matrix runs: the paper's V2I case without traffic, the car-following cases with traffic."""
SOAK_CASES: tuple[str, ...] = ("acc", "cacc", "eco-cacc", "eco-cacc-lc")
"""The cases of the soak (the paper's cases 3-5 and the Figure 7 controller), all with traffic."""
NO_TRAFFIC_BACKEND = "kinematic"
"""Backend of the cases without traffic (exact and fast; the SUMO backend agrees within 1 %)."""
TRAFFIC_BACKEND = "sumo"
"""Backend of the cases with traffic."""
V2V_CAR_FOLLOWING: frozenset[str] = frozenset({"cacc", "eco-cacc", "auto"})
"""Car-following settings that use V2V (a V2V fault changes nothing for the others)."""


def uses_v2v(case_name: str) -> bool:
    """Whether a case's controller uses V2V."""
    from ecodrive.cases import get_case

    return get_case(case_name).car_following in V2V_CAR_FOLLOWING


def applies(case_name: str, condition: FaultCondition) -> bool:
    """Whether running ``case_name`` under ``condition`` can differ from its nominal run."""
    from ecodrive.cases import get_case

    case = get_case(case_name)
    if not condition.v2v_faulty and not condition.spat_faulty:
        return True
    if condition.spat_faulty and case.v2i:
        return True
    return condition.v2v_faulty and case.with_traffic and uses_v2v(case_name)


def backend_for(case_name: str) -> str:
    """The backend a case runs on in the matrix and the soak."""
    from ecodrive.cases import get_case

    return TRAFFIC_BACKEND if get_case(case_name).with_traffic else NO_TRAFFIC_BACKEND


def get_condition(name: str) -> FaultCondition:
    """A condition of :data:`FAULT_MATRIX` by name."""
    if name not in FAULT_MATRIX:
        raise UsageError(f"unknown fault condition {name!r} (known: {', '.join(FAULT_MATRIX)})")
    return FAULT_MATRIX[name]


def fault_task(
    scenario: Scenario,
    case: str,
    condition: FaultCondition,
    seed: int,
    demand_veh_per_hour: float | None = None,
    erratic_share: float | None = None,
    varied: dict[Any, Scenario] | None = None,
) -> RunTask:
    """The task of ``case`` under ``condition`` on its backend (:func:`backend_for`); demand and erratic share
    vary the scenario's traffic (the cross-street flow stays the scenario's). Raises ``UsageError`` for a level
    that makes the scenario invalid."""
    variations = Variations(
        demand_veh_per_hour=None if demand_veh_per_hour is None else float(demand_veh_per_hour),
        erratic_share=None if erratic_share is None else float(erratic_share),
        scale_cross_traffic=False,
        v2v_channel=condition.v2v_channel,
        spat_faults=condition.spat_faults,
    )
    return make_task(scenario, case, seed, backend_for(case), variations, tag=condition.name, varied=varied)


def plan_fault_runs(
    scenario: Scenario,
    cases: Sequence[str] = FAULT_CASES,
    conditions: Sequence[str] | None = None,
    seeds: Sequence[int] = (1, 2, 3),
) -> list[RunTask]:
    """Every (condition, case, seed) run of the matrix, skipping the combinations :func:`applies` rules out."""
    from ecodrive.cases import get_case

    names = [get_case(c).name for c in cases]
    conds = [get_condition(n) for n in (conditions if conditions is not None else FAULT_MATRIX)]
    return [
        fault_task(scenario, case, cond, int(seed))
        for cond in conds
        for case in names
        if applies(case, cond)
        for seed in seeds
    ]


SOAK_DEMANDS_VEH_PER_HOUR: tuple[float, ...] = (300.0, 600.0, 900.0, 1200.0)
"""Arterial demand levels of the soak [veh/h]."""
SOAK_ERRATIC_SHARES: tuple[float, ...] = (0.0, 0.25, 0.5)
"""Erratic-driver shares of the soak [-]."""


def plan_soak_runs(
    scenario: Scenario,
    cases: Sequence[str] = SOAK_CASES,
    demands_veh_per_hour: Sequence[float] = SOAK_DEMANDS_VEH_PER_HOUR,
    erratic_shares: Sequence[float] = SOAK_ERRATIC_SHARES,
    seeds: Sequence[int] = (1, 2, 3, 4, 5),
    condition: str = "nominal",
) -> list[RunTask]:
    """Every (demand, erratic share, seed, case) run of a soak over the scenario's traffic, under one
    condition of the matrix (nominal by default). Raises ``UsageError`` for a scenario without traffic or a
    level outside the scenario schema's bounds."""
    from ecodrive.cases import get_case

    if scenario.traffic is None:
        raise UsageError(f"scenario {scenario.name!r} has no [traffic] table to soak")
    cond = get_condition(condition)
    names = [get_case(c).name for c in cases]
    varied: dict[Any, Scenario] = {}
    return [
        fault_task(scenario, case, cond, int(seed), d, e, varied)
        for d in demands_veh_per_hour
        for e in erratic_shares
        for seed in seeds
        for case in names
    ]


def fault_row(task: RunTask, outcome: RunOutcome) -> dict[str, Any]:
    """A run's row of ``NAME.csv`` (:data:`~ecodrive.experiments.fault_tables.ROW_COLUMNS`)."""
    row = {**row_of(task, outcome), "condition": task.tag}
    return {k: row.get(k) for k in ROW_COLUMNS}


def _violations(task: RunTask, outcome: RunOutcome) -> str | None:
    """What the progress display says about a completed run with a collision or a violation."""
    m = outcome.metrics
    counts = [m.get(k) or 0 for k in ("collisions", "red_light_violations", "stop_sign_violations")]
    if not any(counts):
        return None
    return f"collisions {counts[0]}, red-light violations {counts[1]}, STOP-sign violations {counts[2]}"


def run_tasks(
    tasks: Sequence[RunTask],
    workers: int = 2,
    *,
    scheduler: str | None = None,
    progress: bool = False,
    log: RunLog | None = None,
    description: str = "fault runs",
) -> list[dict[str, Any]]:
    """Run every task through the engine and return their rows (:func:`fault_row`) in the tasks' order; a failed
    run is a row with status ``failed`` and its error. Each finished run is appended to ``log`` if given."""

    def record(task: RunTask, outcome: RunOutcome) -> None:
        if log is not None:
            log.append(fault_row(task, outcome))

    ran = execute(
        tasks,
        workers=workers,
        scheduler=scheduler,
        description=description,
        progress=progress,
        note=_violations,
        on_outcome=record,
    )
    failed = [(t, o) for t, o in zip(tasks, ran.outcomes, strict=True) if not o.ok]
    report_failures("ecodrive", failed)
    return [fault_row(t, o) for t, o in zip(tasks, ran.outcomes, strict=True)]


def run_batch(
    tasks: Sequence[RunTask],
    out_dir: str | Path,
    name: str = "faults",
    groupings: Sequence[tuple[str, Sequence[str]]] = (("By condition and case", ("condition", "case")),),
    title: str = "Fault matrix",
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> tuple[list[dict[str, Any]], Path, Path]:
    """Run ``tasks`` into ``OUT/NAME.csv`` (each finished run appended at once) and write the final
    ``OUT/NAME.csv`` and ``OUT/NAME.md`` (:func:`~ecodrive.experiments.fault_tables.write_results`); prints the
    summary line. ``title`` may hold ``{runs}``, ``{wall_s}`` and ``{where}``. Returns the rows and both paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} exists and is not a folder")
    t0 = time.perf_counter()
    (out / f"{name}.csv").unlink(missing_ok=True)  # this batch's log replaces the previous one
    with RunLog.open(out / f"{name}.csv", ROW_COLUMNS) as log:
        rows = run_tasks(tasks, workers, scheduler=scheduler, progress=progress, log=log, description=name)
    wall_s = time.perf_counter() - t0
    where = f"Dask cluster at {scheduler}" if scheduler else f"{workers} workers"
    heading = title.format(runs=len(rows), wall_s=wall_s, where=where)
    csv_path, md_path = write_results(rows, out, name, groupings, heading)
    print(summary_line(totals(rows), wall_s, csv_path, md_path))
    return rows, csv_path, md_path


def add_fault_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``python -m ecodrive.experiments.faults``."""
    parser.add_argument(
        "scenario", nargs="?", default="arlington", help="built-in scenario name or TOML path"
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--seeds", type=int, default=3, help="number of seeds, 1..N (default 3)")
    parser.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on this Dask scheduler")
    parser.add_argument("--cases", default=",".join(FAULT_CASES), help="comma-separated cases")
    parser.add_argument("--conditions", default=None, help="comma-separated conditions (default: all)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(func=faults_command)


def faults_command(args: argparse.Namespace) -> int:
    """Run the fault matrix, write its CSV and table; 1 if a run failed or was unsafe, else 0."""
    from ecodrive.scenario import load_scenario

    if args.seeds < 1:
        raise UsageError(f"--seeds must be >= 1, got {args.seeds}")
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    sc = load_scenario(args.scenario)
    conditions = args.conditions.split(",") if args.conditions else None
    tasks = plan_fault_runs(sc, args.cases.split(","), conditions, range(1, args.seeds + 1))
    rows, _, _ = run_batch(
        tasks, args.out, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress
    )
    return 0 if all_clean(totals(rows)) else 1


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m ecodrive.experiments.faults``: run the fault matrix, with the ``ecodrive`` command's exit codes."""
    parser = OneLineParser(prog="python -m ecodrive.experiments.faults", description=__doc__.split("\n")[0])
    add_fault_arguments(parser)
    return run_command(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
