"""The fault matrix: communication faults as data, and a runner that drives the study's cases through them.

A :class:`FaultCondition` is a V2V channel (latency, loss, timeout) and SPaT faults (loss, staleness, wrong
states, a broadcaster whose timing is off), see :mod:`ecodrive.sim.v2x`. :data:`FAULT_MATRIX` holds the conditions
documented in ``docs/reliability.md``. :func:`plan_fault_runs` crosses cases, conditions and seeds (a V2V-only
condition is skipped for a case that uses no V2V: it would repeat the nominal run), :func:`run_tasks` runs each
in its own spawned process (libsumo holds one simulation per process) through a
:class:`concurrent.futures.ProcessPoolExecutor` with ``max_tasks_per_child=1``, and :func:`write_results`
writes ``OUT/NAME.csv`` (one row per run) and ``OUT/NAME.md`` (a table per condition and case).

The same task type and runner serve the soak (``benchmarks/soak.py``), whose tasks also vary the demand and the
erratic share of the scenario's traffic.

Command line::

    python -m ecodrive.experiments.faults --out out/faults --seeds 3 --workers 2
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import io
import math
import multiprocessing as mp
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ecodrive.atomic import write_text
from ecodrive.errors import EcodriveError, UsageError
from ecodrive.scenario import Scenario
from ecodrive.sim.v2x import SpatFaults, V2VChannelParams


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

ROW_COLUMNS: tuple[str, ...] = (
    "case",
    "condition",
    "seed",
    "demand_veh_per_hour",
    "erratic_share",
    "backend",
    "status",
    "error",
    "wall_time_s",
    "fuel_g",
    "travel_time_s",
    "stops",
    "collisions",
    "red_light_violations",
    "stop_sign_violations",
    "min_gap_m",
    "min_ttc_s",
    "min_accel_mps2",
    "max_accel_mps2",
    "max_abs_jerk_mps3",
    "p95_abs_jerk_mps3",
    "share_abs_accel_over_2_mps2",
    "spat_untrusted_time_s",
    "v2v_messages_sent",
    "v2v_messages_lost",
    "lane_changes",
    "mode_changes",
)
"""Columns of the CSV: the run's identity, status, then its metrics (``ecodrive.report.metrics``)."""


@dataclass(frozen=True)
class FaultRun:
    """One run of the matrix or the soak (picklable: it goes to a worker process)."""

    case: str
    """Case name."""
    condition: FaultCondition
    """The communication condition."""
    seed: int
    """Traffic seed (also the seed of the V2V and SPaT loss draws)."""
    scenario: Scenario
    """The base scenario."""
    backend: str
    """``"sumo"`` or ``"kinematic"``."""
    demand_veh_per_hour: float | None = None
    """Arterial demand of the run (``None``: the scenario's) [veh/h]."""
    erratic_share: float | None = None
    """Erratic-driver share of the run (``None``: the scenario's) [-]."""

    def label(self) -> str:
        """A short human-readable identity."""
        parts = [self.case, self.condition.name, f"seed={self.seed}"]
        if self.demand_veh_per_hour is not None:
            parts.append(f"demand={self.demand_veh_per_hour:g}")
        if self.erratic_share is not None:
            parts.append(f"erratic={self.erratic_share:g}")
        return " ".join(parts)

    def run_scenario(self) -> Scenario:
        """The scenario at the run's demand and erratic share."""
        update: dict[str, float] = {}
        if self.demand_veh_per_hour is not None:
            update["arterial_veh_per_hour"] = float(self.demand_veh_per_hour)
        if self.erratic_share is not None:
            update["erratic_share"] = float(self.erratic_share)
        if not update:
            return self.scenario
        if self.scenario.traffic is None:
            raise UsageError(f"scenario {self.scenario.name!r} has no [traffic] table to vary")
        return self.scenario.with_traffic(self.scenario.traffic.model_copy(update=update))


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


def plan_fault_runs(
    scenario: Scenario,
    cases: Sequence[str] = FAULT_CASES,
    conditions: Sequence[str] | None = None,
    seeds: Sequence[int] = (1, 2, 3),
) -> list[FaultRun]:
    """Every (condition, case, seed) run of the matrix, skipping the combinations :func:`applies` rules out."""
    from ecodrive.cases import get_case

    names = [get_case(c).name for c in cases]
    conds = [get_condition(n) for n in (conditions if conditions is not None else FAULT_MATRIX)]
    return [
        FaultRun(case, cond, int(seed), scenario, backend_for(case))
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
) -> list[FaultRun]:
    """Every (demand, erratic share, seed, case) run of a soak over the scenario's traffic, under one
    condition of the matrix (nominal by default)."""
    from ecodrive.cases import get_case

    if scenario.traffic is None:
        raise UsageError(f"scenario {scenario.name!r} has no [traffic] table to soak")
    cond = get_condition(condition)
    names = [get_case(c).name for c in cases]
    return [
        FaultRun(case, cond, int(seed), scenario, backend_for(case), float(d), float(e))
        for d in demands_veh_per_hour
        for e in erratic_shares
        for seed in seeds
        for case in names
    ]


def _scalar(value: Any) -> Any:
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return None


def run_one(task: FaultRun) -> dict[str, Any]:
    """Run one task and return its row (:data:`ROW_COLUMNS`); never raises: a failed run is a row with status
    ``failed`` and the error."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "case": task.case,
        "condition": task.condition.name,
        "seed": task.seed,
        "demand_veh_per_hour": task.demand_veh_per_hour,
        "erratic_share": task.erratic_share,
        "backend": task.backend,
    }
    try:
        from ecodrive.cases import get_case
        from ecodrive.sim.runner import run_case

        result = run_case(
            task.run_scenario(),
            get_case(task.case),
            backend=task.backend,
            seed=task.seed,
            v2v_channel=task.condition.v2v_channel,
            spat_faults=task.condition.spat_faults,
        )
        s = result.summary
        row.update({k: _scalar(s.get(k)) for k in ROW_COLUMNS if k in s and k not in row})
        row["status"], row["error"] = "ok", ""
    except Exception as exc:
        row["status"], row["error"] = "failed", " ".join(f"{type(exc).__name__}: {exc}".split())
    row["wall_time_s"] = round(time.perf_counter() - t0, 3)
    return {k: row.get(k) for k in ROW_COLUMNS}


def run_tasks(
    tasks: Sequence[FaultRun],
    workers: int = 2,
    on_row: Callable[[FaultRun, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every task, each in a fresh spawned process, ``workers`` at a time; rows in the tasks' order.

    A worker process that dies (e.g. SUMO crashing the interpreter) breaks the pool and every run in flight
    with it: those runs are run again, each alone in its own pool, so that only the one whose process dies
    again is recorded as failed. ``on_row`` is called as each run finishes.
    """
    if workers < 1:
        raise UsageError(f"workers must be >= 1, got {workers}")
    rows: dict[int, dict[str, Any]] = {}
    ctx = mp.get_context("spawn")

    def record(i: int, row: dict[str, Any]) -> None:
        rows[i] = row
        if on_row is not None:
            on_row(tasks[i], row)

    suspects: list[int] = []
    pending = list(range(len(tasks)))
    while pending:
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, max_tasks_per_child=1) as pool:
            futures = {pool.submit(run_one, tasks[i]): i for i in pending}
            for fut in cf.as_completed(futures):
                i = futures[fut]
                try:
                    record(i, fut.result())
                except BrokenProcessPool:
                    suspects.append(i)
        for i in suspects:
            with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx, max_tasks_per_child=1) as alone:
                try:
                    record(i, alone.submit(run_one, tasks[i]).result())
                except BrokenProcessPool:
                    record(i, _failed_row(tasks[i], "the run's process died"))
        suspects = []
        pending = [i for i in pending if i not in rows]
    return [rows[i] for i in range(len(tasks))]


def _failed_row(task: FaultRun, message: str) -> dict[str, Any]:
    row = {k: None for k in ROW_COLUMNS}
    row.update(
        case=task.case,
        condition=task.condition.name,
        seed=task.seed,
        demand_veh_per_hour=task.demand_veh_per_hour,
        erratic_share=task.erratic_share,
        backend=task.backend,
        status="failed",
        error=message,
    )
    return row


def rows_to_csv(rows: Iterable[Mapping[str, Any]]) -> str:
    """The rows as CSV text with :data:`ROW_COLUMNS`."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(ROW_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else r.get(k) for k in ROW_COLUMNS})
    return buf.getvalue()


def _num(row: Mapping[str, Any], key: str) -> float:
    v = row.get(key)
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return x


def _agg(values: list[float], how: str) -> float:
    xs = [x for x in values if math.isfinite(x)]
    if not xs:
        return math.nan
    return {"sum": sum(xs), "mean": sum(xs) / len(xs), "min": min(xs), "max": max(xs)}[how]


def _fmt(x: float, nd: int = 1) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{nd}f}"


def summary_table(rows: Sequence[Mapping[str, Any]], group_by: Sequence[str] = ("condition", "case")) -> str:
    """A markdown table with one line per group: runs, failures, collisions, red-light and STOP-sign violations
    (sums), mean fuel and travel time, mean time without trusted SPaT, the smallest gap and acceleration, the
    mean and largest share of time with |a| > 2 m/s^2, the mean 95th-percentile jerk and the largest jerk."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(k) for k in group_by), []).append(r)
    head = [
        *group_by,
        "runs",
        "failed",
        "collisions",
        "red-light viol.",
        "STOP viol.",
        "fuel [g]",
        "time [s]",
        "no-SPaT time [s]",
        "min gap [m]",
        "min accel [m/s2]",
        "mean share abs(a)>2",
        "max share abs(a)>2",
        "mean p95 jerk [m/s3]",
        "max jerk [m/s3]",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]

        def col(name: str, how: str, src: list[Mapping[str, Any]] = ok) -> float:
            return _agg([_num(r, name) for r in src], how)

        cells = [
            *("-" if k is None else (f"{k:g}" if isinstance(k, float) else str(k)) for k in key),
            str(len(rs)),
            str(len(rs) - len(ok)),
            _fmt(col("collisions", "sum"), 0),
            _fmt(col("red_light_violations", "sum"), 0),
            _fmt(col("stop_sign_violations", "sum"), 0),
            _fmt(col("fuel_g", "mean")),
            _fmt(col("travel_time_s", "mean")),
            _fmt(col("spat_untrusted_time_s", "mean")),
            _fmt(col("min_gap_m", "min"), 2),
            _fmt(col("min_accel_mps2", "min"), 2),
            _fmt(col("share_abs_accel_over_2_mps2", "mean"), 4),
            _fmt(col("share_abs_accel_over_2_mps2", "max"), 4),
            _fmt(col("p95_abs_jerk_mps3", "mean"), 2),
            _fmt(col("max_abs_jerk_mps3", "max")),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def totals(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Runs, failures and the summed collisions and violations of a set of rows."""
    ok = [r for r in rows if r.get("status") == "ok"]
    return {
        "runs": float(len(rows)),
        "failed": float(len(rows) - len(ok)),
        "collisions": _agg([_num(r, "collisions") for r in ok], "sum") if ok else 0.0,
        "red_light_violations": _agg([_num(r, "red_light_violations") for r in ok], "sum") if ok else 0.0,
        "stop_sign_violations": _agg([_num(r, "stop_sign_violations") for r in ok], "sum") if ok else 0.0,
    }


def all_clean(t: Mapping[str, float]) -> bool:
    """No failed run, no collision, no red-light and no STOP-sign violation in :func:`totals`."""
    return all(t[k] == 0 for k in ("failed", "collisions", "red_light_violations", "stop_sign_violations"))


def summary_line(t: Mapping[str, float], wall_s: float, csv_path: Path, md_path: Path) -> str:
    """The one-line outcome of a batch of runs (:func:`totals`), printed at the end of a command."""
    return (
        f"{int(t['runs'])} runs in {wall_s:.0f} s, {int(t['failed'])} failed; collisions {t['collisions']:g}, "
        f"red-light violations {t['red_light_violations']:g}, STOP-sign violations "
        f"{t['stop_sign_violations']:g}; wrote {csv_path} and {md_path}"
    )


def write_results(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    name: str = "faults",
    groupings: Sequence[tuple[str, Sequence[str]]] = (("By condition and case", ("condition", "case")),),
    title: str = "Fault matrix",
) -> tuple[Path, Path]:
    """Write ``OUT/NAME.csv`` and ``OUT/NAME.md`` (the totals, then one table per grouping) atomically;
    returns their paths."""
    out = Path(out_dir)
    csv_path = write_text(out / f"{name}.csv", rows_to_csv(rows))
    t = totals(rows)
    parts = [
        f"# {title}\n\n{int(t['runs'])} runs, {int(t['failed'])} failed; collisions {t['collisions']:g}, "
        f"red-light violations {t['red_light_violations']:g}, STOP-sign violations "
        f"{t['stop_sign_violations']:g}.\n"
    ]
    for heading, keys in groupings:
        parts.append(f"\n## {heading}\n\n" + summary_table(rows, keys))
    md_path = write_text(out / f"{name}.md", "".join(parts))
    return csv_path, md_path


def progress_printer(total: int) -> Callable[[FaultRun, dict[str, Any]], None]:
    """A callback for :func:`run_tasks` printing each finished run (and any failure or violation) on stderr."""
    done = [0]

    def show(task: FaultRun, row: dict[str, Any]) -> None:
        done[0] += 1
        flags = ""
        if row.get("status") != "ok":
            flags = f" FAILED: {row.get('error')}"
        elif any(_num(row, k) > 0 for k in ("collisions", "red_light_violations", "stop_sign_violations")):
            flags = (
                f" collisions {row.get('collisions')}, red {row.get('red_light_violations')}, "
                f"STOP {row.get('stop_sign_violations')}"
            )
        print(f"[{done[0]}/{total}] {task.label()}: {row.get('wall_time_s')} s{flags}", file=sys.stderr)

    return show


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m ecodrive.experiments.faults``: run the fault matrix and write its CSV and table."""
    from ecodrive.scenario import load_scenario

    ap = argparse.ArgumentParser(
        prog="python -m ecodrive.experiments.faults", description=__doc__.split("\n")[0]
    )
    ap.add_argument("scenario", nargs="?", default="arlington", help="built-in scenario name or TOML path")
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--seeds", type=int, default=3, help="number of seeds, 1..N (default 3)")
    ap.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    ap.add_argument("--cases", default=",".join(FAULT_CASES), help="comma-separated cases")
    ap.add_argument("--conditions", default=None, help="comma-separated conditions (default: all)")
    args = ap.parse_args(argv)
    try:
        if args.seeds < 1:
            raise UsageError(f"--seeds must be >= 1, got {args.seeds}")
        sc = load_scenario(args.scenario)
        conditions = args.conditions.split(",") if args.conditions else None
        tasks = plan_fault_runs(sc, args.cases.split(","), conditions, range(1, args.seeds + 1))
        t0 = time.perf_counter()
        rows = run_tasks(tasks, args.workers, progress_printer(len(tasks)))
        csv_path, md_path = write_results(rows, args.out)
    except EcodriveError as exc:
        print(f"faults: error: {exc}", file=sys.stderr)
        return exc.exit_code
    t = totals(rows)
    print(summary_line(t, time.perf_counter() - t0, csv_path, md_path))
    return 0 if all_clean(t) else 1


if __name__ == "__main__":
    sys.exit(main())
