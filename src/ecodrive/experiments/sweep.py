"""Monte Carlo sweeps: many runs of the study's cases over traffic seeds and swept levels, with resume and statistics.

The run list is the product of the cases, the seeds ``seed0 .. seed0 + N - 1`` and, when swept, the levels of
arterial demand, erratic-driver share and a shift of every signal offset. A run is identified by its
:class:`RunKey` ``(case, seed, demand, erratic, shift)``; a level that is not swept is left empty.

- Demand: the scenario's ``traffic.arterial_veh_per_hour`` is set to the level; the cross-street flow is scaled in
  proportion (same ratio of cross to arterial traffic as the scenario, capped at the scenario schema's 1,500 veh/h),
  or kept as it is with ``scale_cross_traffic=False`` (``--keep-cross-traffic``).
- Erratic share: ``traffic.erratic_share`` is set to the level.
- Offset shift: ``shift`` seconds are added to every signal's ``offset_s``, modulo its cycle. With a common shift
  the signals keep their coordination with one another and move with respect to the ego's departure.

Every run executes in its own process (see :mod:`ecodrive.experiments.executors`: a local pool of spawned
processes, or a Dask cluster with ``scheduler``). The worker function :func:`run_task` imports the runner, and
through it libsumo, only inside the worker; the parent never imports SUMO. Each finished run is appended at once
to ``OUT/runs.csv`` (flushed and fsync'ed, see :mod:`ecodrive.experiments.runlog`); a sweep started again on the
same folder skips the keys already there with status ``ok`` and redoes the others, so an interrupted sweep
resumes where it stopped. A run that raises, or whose process dies, is recorded as ``failed`` with its message and
the sweep goes on. At the end ``OUT/stats.csv`` (:func:`~ecodrive.report.stats.compute_stats`, recomputable
from ``runs.csv`` alone) and ``OUT/distributions.png`` are written atomically.

``OUT/sweep.json`` records what must not change between a sweep and its resumption: the scenario (by
fingerprint), the backend and the cross-traffic rule. Cases, seeds and levels may be added: the new keys run, the
old ones are reused.

The command line (``ecodrive sweep``) is :func:`add_sweep_arguments` and :func:`sweep_command`.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from ecodrive.errors import ScenarioError, UsageError
from ecodrive.experiments.executors import run_dask, run_local
from ecodrive.experiments.runlog import RunLog, one_line
from ecodrive.provenance import code_fingerprint
from ecodrive.report.stats import DEFAULT_REFERENCE, EXTRA_PAIRS, KEY_COLUMNS

if TYPE_CHECKING:  # the scenario models (pydantic) load when a sweep starts: the CLI's parser stays light
    from ecodrive.scenario import Scenario

Backend = Literal["sumo", "kinematic"]

METRIC_COLUMNS: tuple[str, ...] = (
    "scenario",
    "backend",
    "case_number",
    "with_traffic",
    "fuel_model",
    "fuel_g",
    "fuel_g_hbefa",
    "fuel_l_per_100km",
    "distance_m",
    "travel_time_s",
    "stops",
    "idle_time_s",
    "collisions",
    "red_light_violations",
    "stop_sign_violations",
    "max_speed_over_limit_mps",
    "max_accel_mps2",
    "min_accel_mps2",
    "max_abs_jerk_mps3",
    "min_gap_m",
    "min_ttc_s",
    "lane_changes",
    "mode_changes",
)
"""The scalar entries of a run's summary kept in ``runs.csv`` (see ``ecodrive.report.metrics``)."""
RUN_COLUMNS: tuple[str, ...] = (*KEY_COLUMNS, "status", "error", "wall_time_s", *METRIC_COLUMNS)
"""The columns of ``runs.csv``: the key, the status (``ok``/``failed``), the error, the run's wall time [s]."""
REQUIRED_COLUMNS: tuple[str, ...] = (*KEY_COLUMNS, "status", "error")
"""Columns an existing ``runs.csv`` must have to be resumed."""
RUNS_CSV = "runs.csv"
"""File name of the run log in the output folder."""
STATS_CSV = "stats.csv"
"""File name of the statistics in the output folder."""
FIGURE_PNG = "distributions.png"
"""File name of the figure in the output folder."""
SWEEP_JSON = "sweep.json"
"""File name of the sweep's invariants (scenario fingerprint, backend, cross-traffic rule)."""
MAX_LEVELS = 1000
"""Largest number of values a range may expand to (a typo guard) [-]."""
MAX_CROSS_VEH_PER_HOUR = 1500.0
"""Upper bound of ``traffic.cross_veh_per_hour`` in the scenario schema; scaled cross flows are capped here [veh/h]."""
DEMAND_BOUNDS_VEH_PER_HOUR = (0.0, 3000.0)
"""Allowed arterial demand levels (the scenario schema's bounds) [veh/h]."""
ERRATIC_BOUNDS = (0.0, 1.0)
"""Allowed erratic shares [-]."""
SHIFT_BOUNDS_S = (-3600.0, 3600.0)
"""Allowed signal-offset shifts (applied modulo each cycle, so larger values add nothing) [s]."""
LEVEL_DIGITS = 9
"""Levels are rounded to this many decimals, so that ``0:0.3:0.1`` gives 0.3 and not 0.30000000000000004."""
MAX_FAILURES_SHOWN = 10
"""How many failed runs the command lists on stderr."""

_SUMO_LOCK = threading.Lock()
"""libsumo holds one simulation per process: a Dask worker with several threads runs its SUMO runs one at a time."""


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _canon(value: float) -> float:
    """A level rounded to :data:`LEVEL_DIGITS` decimals (-0.0 becomes 0.0)."""
    return round(float(value), LEVEL_DIGITS) + 0.0


def parse_range(
    text: str, name: str = "range", bounds: tuple[float, float] | None = None
) -> tuple[float, ...]:
    """The values of ``LO:HI:STEP`` (``LO``, ``LO + STEP``, ... up to ``HI`` inclusive) or of a single ``V``.

    Raises ``UsageError`` with the reason for a malformed range, a step that is not positive, ``HI < LO``, more
    than :data:`MAX_LEVELS` values, or a value outside ``bounds``.
    """
    parts = text.strip().split(":")
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{name} {text!r}: expected LO:HI:STEP or a single number") from None
    if len(numbers) not in (1, 3) or not all(math.isfinite(x) for x in numbers):
        raise UsageError(f"{name} {text!r}: expected LO:HI:STEP or a single number")
    if len(numbers) == 1:
        values: tuple[float, ...] = (_canon(numbers[0]),)
    else:
        lo, hi, step = numbers
        if step <= 0:
            raise UsageError(f"{name} {text!r}: STEP must be positive")
        if hi < lo:
            raise UsageError(f"{name} {text!r}: HI must not be below LO")
        count = math.floor((hi - lo) / step + 1e-9) + 1
        if count > MAX_LEVELS:
            raise UsageError(f"{name} {text!r}: {count} values, more than {MAX_LEVELS}")
        values = tuple(dict.fromkeys(_canon(lo + i * step) for i in range(count)))
    if bounds is not None:
        for v in values:
            if not bounds[0] <= v <= bounds[1]:
                raise UsageError(f"{name} {text!r}: {v:g} is outside [{bounds[0]:g}, {bounds[1]:g}]")
    return values


@dataclass(frozen=True)
class RunKey:
    """The identity of one run of a sweep."""

    case: str
    """Case registry name (``ecodrive.cases``)."""
    seed: int
    """Traffic and SUMO seed: the same seed gives the same background traffic to every case."""
    demand_veh_per_hour: float | None = None
    """Arterial demand level [veh/h], or ``None`` when not swept (the scenario's)."""
    erratic_share: float | None = None
    """Share of erratic drivers [-], or ``None`` when not swept."""
    offset_shift_s: float | None = None
    """Shift added to every signal offset [s], or ``None`` when not swept."""

    def to_row(self) -> dict[str, Any]:
        """The key's columns of ``runs.csv``."""
        return {
            "case": self.case,
            "seed": self.seed,
            "demand_veh_per_hour": self.demand_veh_per_hour,
            "erratic_share": self.erratic_share,
            "offset_shift_s": self.offset_shift_s,
        }

    @classmethod
    def from_row(cls, row: Mapping[str, str]) -> RunKey:
        """The key of a ``runs.csv`` row (as text). Raises ``ValueError`` for a malformed one."""

        def level(name: str) -> float | None:
            text = (row.get(name) or "").strip()
            return None if text == "" else _canon(float(text))

        return cls(
            case=row["case"],
            seed=int(float(row["seed"])),
            demand_veh_per_hour=level("demand_veh_per_hour"),
            erratic_share=level("erratic_share"),
            offset_shift_s=level("offset_shift_s"),
        )

    def label(self) -> str:
        """A short human-readable name, e.g. ``acc seed=3 demand=600``."""
        parts = [self.case, f"seed={self.seed}"]
        for name, value in (
            ("demand", self.demand_veh_per_hour),
            ("erratic", self.erratic_share),
            ("shift", self.offset_shift_s),
        ):
            if value is not None:
                parts.append(f"{name}={value:g}")
        return " ".join(parts)


def vary_scenario(
    scenario: Scenario,
    *,
    demand_veh_per_hour: float | None = None,
    erratic_share: float | None = None,
    offset_shift_s: float | None = None,
    scale_cross_traffic: bool = True,
) -> Scenario:
    """A copy of ``scenario`` at the given levels (``None`` leaves a level as it is), validated again.

    See the module docstring for how each level is applied. Raises ``UsageError`` if a traffic level is asked of
    a scenario without traffic, ``ScenarioError`` if the result is not a valid scenario.
    """
    from ecodrive.scenario import scenario_from_dict

    data = scenario.model_dump(mode="python")
    if demand_veh_per_hour is not None or erratic_share is not None:
        if scenario.traffic is None:
            raise UsageError(
                f"scenario {scenario.name!r} has no [traffic] table: --demand and --erratic need one"
            )
        traffic = dict(data["traffic"])
        if demand_veh_per_hour is not None:
            base = scenario.traffic.arterial_veh_per_hour
            traffic["arterial_veh_per_hour"] = float(demand_veh_per_hour)
            if scale_cross_traffic and base > 0:
                cross = scenario.traffic.cross_veh_per_hour * float(demand_veh_per_hour) / base
                traffic["cross_veh_per_hour"] = round(min(cross, MAX_CROSS_VEH_PER_HOUR), 6)
        if erratic_share is not None:
            traffic["erratic_share"] = float(erratic_share)
        data["traffic"] = traffic
    if offset_shift_s is not None and offset_shift_s != 0.0:
        signals = []
        for sig in data["route"]["signals"]:
            cycle = float(sig["cycle_s"])
            offset = round((float(sig["offset_s"]) + float(offset_shift_s)) % cycle, LEVEL_DIGITS)
            signals.append({**sig, "offset_s": 0.0 if offset >= cycle else offset + 0.0})
        data["route"] = {**data["route"], "signals": signals}
    return scenario_from_dict(data, scenario.source)


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep: one scenario, cases, seeds and optional levels."""

    scenario: Scenario
    """The base scenario."""
    cases: tuple[str, ...]
    """Case names or numbers (duplicates are dropped)."""
    seeds: tuple[int, ...]
    """Traffic seeds."""
    backend: Backend = "sumo"
    """Simulation backend of every run."""
    demand_veh_per_hour: tuple[float, ...] | None = None
    """Arterial demand levels [veh/h], or ``None`` for the scenario's."""
    erratic_share: tuple[float, ...] | None = None
    """Erratic-driver shares [-], or ``None`` for the scenario's."""
    offset_shift_s: tuple[float, ...] | None = None
    """Shifts of every signal offset [s], or ``None`` for none."""
    scale_cross_traffic: bool = True
    """Scale the cross-street flow with the arterial demand (else keep the scenario's)."""

    def case_names(self) -> tuple[str, ...]:
        """The registry names of the cases, in order, without duplicates. Raises ``UsageError``."""
        from ecodrive.cases import get_case

        if not self.cases:
            raise UsageError("no cases given")
        return tuple(dict.fromkeys(get_case(c).name for c in self.cases))

    def validate(self) -> None:
        """Check the spec before anything runs; raises ``UsageError`` with the reason."""
        from ecodrive.cases import get_case

        if self.backend not in ("sumo", "kinematic"):
            raise UsageError(f"unknown backend {self.backend!r} (known: sumo, kinematic)")
        if not self.seeds:
            raise UsageError("no seeds given")
        if len(set(self.seeds)) != len(self.seeds):
            raise UsageError("the seeds must be distinct")
        if (self.demand_veh_per_hour or self.erratic_share) and self.scenario.traffic is None:
            raise UsageError(
                f"scenario {self.scenario.name!r} has no [traffic] table: cannot sweep demand or erratic share"
            )
        if self.backend == "kinematic":
            for name in self.case_names():
                case = get_case(name)
                if case.driver == "sumo":
                    raise UsageError(
                        f"case {name!r} is driven by SUMO's own driver model: use --backend sumo"
                    )
                if case.with_traffic and self.scenario.traffic is not None:
                    raise UsageError(
                        f"case {name!r} runs with traffic, which the kinematic backend does not simulate: "
                        "use --backend sumo"
                    )

    def run_keys(self) -> list[RunKey]:
        """Every run's key, ordered by level, then seed, then case (so paired runs finish close together)."""
        cases = self.case_names()
        demands = self.demand_veh_per_hour or (None,)
        erratics = self.erratic_share or (None,)
        shifts = self.offset_shift_s or (None,)
        return [
            RunKey(case, int(seed), d, e, sh)
            for d in demands
            for e in erratics
            for sh in shifts
            for seed in self.seeds
            for case in cases
        ]


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run (picklable)."""

    key: RunKey
    """The run's identity."""
    scenario: Scenario
    """The scenario at the run's levels."""
    backend: Backend
    """Simulation backend."""
    code_fingerprint: str | None = None
    """The sweep's :func:`ecodrive.provenance.code_fingerprint`: a worker running other code refuses the run."""


@dataclass(frozen=True)
class RunOutcome:
    """What a worker sends back."""

    key: RunKey
    """The run's identity."""
    status: Literal["ok", "failed"]
    """Whether the run completed."""
    error: str = ""
    """The error message of a failed run (one line)."""
    metrics: dict[str, Any] = field(default_factory=dict)
    """The summary's scalar metrics (:data:`METRIC_COLUMNS`) of a completed run."""
    wall_time_s: float = math.nan
    """Wall time of the run in its worker [s]."""

    def to_row(self) -> dict[str, Any]:
        """The run's row of ``runs.csv``."""
        return {
            **self.key.to_row(),
            "status": self.status,
            "error": self.error,
            "wall_time_s": round(self.wall_time_s, 3) if math.isfinite(self.wall_time_s) else None,
            **self.metrics,
        }


def _scalar(value: Any) -> Any:
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return None


def run_task(task: RunTask) -> RunOutcome:
    """Run one task (the worker function). Never raises: an exception becomes a failed outcome.

    Imports the runner (and so libsumo) here, in the worker process.
    """
    t0 = time.perf_counter()
    worker_code = code_fingerprint()
    if task.code_fingerprint is not None and task.code_fingerprint != worker_code:
        return RunOutcome(
            task.key,
            "failed",
            f"ecodrive's code in this worker ({worker_code}) is not the sweep's ({task.code_fingerprint}): "
            "it changed since the sweep started, or the worker has another version installed",
            {},
            time.perf_counter() - t0,
        )
    try:
        from ecodrive.cases import get_case
        from ecodrive.sim.runner import run_case

        case = get_case(task.key.case)
        guard = _SUMO_LOCK if task.backend == "sumo" else contextlib.nullcontext()
        with guard:
            result = run_case(task.scenario, case, backend=task.backend, seed=task.key.seed)
        metrics = {k: _scalar(result.summary.get(k)) for k in METRIC_COLUMNS}
        return RunOutcome(task.key, "ok", "", metrics, time.perf_counter() - t0)
    except Exception as exc:
        message = one_line(f"{type(exc).__name__}: {exc}")
        return RunOutcome(task.key, "failed", message, {}, time.perf_counter() - t0)


def plan_runs(spec: SweepSpec) -> list[RunTask]:
    """The tasks of a sweep (validates the spec; each level's scenario is built once)."""
    spec.validate()
    scenarios: dict[tuple[float | None, ...], Scenario] = {}
    tasks = []
    for key in spec.run_keys():
        levels = (key.demand_veh_per_hour, key.erratic_share, key.offset_shift_s)
        if levels not in scenarios:
            try:
                scenarios[levels] = vary_scenario(
                    spec.scenario,
                    demand_veh_per_hour=key.demand_veh_per_hour,
                    erratic_share=key.erratic_share,
                    offset_shift_s=key.offset_shift_s,
                    scale_cross_traffic=spec.scale_cross_traffic,
                )
            except ScenarioError as exc:
                raise UsageError(f"{key.label()}: the varied scenario is invalid: {exc}") from None
        tasks.append(RunTask(key, scenarios[levels], spec.backend, code_fingerprint()))
    return tasks


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`run_sweep`."""

    out_dir: Path
    """The output folder."""
    n_planned: int
    """Runs in the sweep."""
    n_skipped: int
    """Runs already in ``runs.csv`` with status ok (not redone)."""
    n_ok: int
    """Runs completed by this call."""
    n_failed: int
    """Runs that failed in this call."""
    wall_time_s: float
    """Wall time of this call [s]."""
    where: str
    """Where the runs executed, e.g. ``"2 local processes"``."""
    failures: tuple[RunOutcome, ...] = ()
    """The failed runs of this call."""
    dropped_lines: int = 0
    """Partial or malformed lines dropped from ``runs.csv`` before resuming."""

    @property
    def runs_csv(self) -> Path:
        """The run log."""
        return self.out_dir / RUNS_CSV

    @property
    def stats_csv(self) -> Path:
        """The statistics."""
        return self.out_dir / STATS_CSV

    @property
    def figure_png(self) -> Path:
        """The distributions figure."""
        return self.out_dir / FIGURE_PNG


def _check_invariants(out_dir: Path, spec: SweepSpec) -> None:
    """Refuse to resume a folder that holds a sweep of another scenario, backend, cross-traffic rule or version
    of ecodrive's code (runs of different code are not comparable)."""
    from ecodrive.atomic import write_json

    meta = {
        "scenario": spec.scenario.name,
        "scenario_fingerprint": spec.scenario.fingerprint(),
        "backend": spec.backend,
        "scale_cross_traffic": spec.scale_cross_traffic,
        "code_fingerprint": code_fingerprint(),
    }
    path = out_dir / SWEEP_JSON
    if path.is_file():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = None
        if isinstance(old, dict):
            changed = [k for k in meta if k in old and old[k] != meta[k]]
            if "code_fingerprint" not in old and _has_runs(out_dir / RUNS_CSV):
                raise UsageError(
                    f"{out_dir} holds runs of an ecodrive that did not record its code fingerprint: they may "
                    "come from other code and are not comparable; use another --out folder"
                )
            if changed:
                what = ", ".join(f"{k} {old[k]!r} -> {meta[k]!r}" for k in changed)
                why = (
                    " (runs of another version of ecodrive's code are not comparable)"
                    if "code_fingerprint" in changed
                    else ""
                )
                raise UsageError(
                    f"{out_dir} holds a sweep with another {what}{why}: use another --out folder"
                )
    write_json(path, meta)


def _has_runs(runs_csv: Path) -> bool:
    """Whether a run log holds at least one run (a line after its header)."""
    try:
        with runs_csv.open(encoding="utf-8") as fh:
            return sum(1 for line, _ in zip(fh, range(2), strict=False) if line.strip()) > 1
    except OSError:
        return False


def _progress(enabled: bool) -> Any:
    """A rich progress bar on stderr (runs done, ok, failed, elapsed, remaining)."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("ok [green]{task.fields[ok]}[/] failed [red]{task.fields[failed]}[/]"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        disable=not enabled,
    )


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    reference: str | None = DEFAULT_REFERENCE,
    progress: bool = True,
    runner: Callable[[RunTask], RunOutcome] = run_task,
) -> SweepResult:
    """Run a sweep into ``out_dir`` (resuming it if it holds one), then write its statistics and figure.

    ``workers`` local processes (default: the number of cores), or the Dask cluster at ``scheduler``.
    ``reference`` is the reference case of the paired reductions. ``runner`` is the worker function (a
    module-level function, importable in the workers; :func:`run_task` unless testing).
    """
    t0 = time.perf_counter()
    tasks = plan_runs(spec)
    n_workers = default_workers() if workers is None else int(workers)
    if n_workers < 1:
        raise UsageError(f"--workers must be at least 1 (got {n_workers})")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    _check_invariants(out, spec)
    failures: list[RunOutcome] = []
    n_ok = 0
    with RunLog.open(out / RUNS_CSV, RUN_COLUMNS, REQUIRED_COLUMNS) as log:
        done: set[RunKey] = set()
        for row in log.rows:
            if row.get("status") == "ok":
                with contextlib.suppress(KeyError, ValueError):
                    done.add(RunKey.from_row(row))
        todo = [t for t in tasks if t.key not in done]
        n_local = min(n_workers, max(len(todo), 1))
        where = (
            f"Dask cluster at {scheduler}"
            if scheduler
            else f"{n_local} local process{'' if n_local == 1 else 'es'}"
        )
        with _progress(progress) as bar:
            job = bar.add_task(
                f"sweep {spec.scenario.name} ({spec.backend})", total=len(todo), ok=0, failed=0
            )

            def record(task: RunTask, outcome: RunOutcome | None, error: str | None) -> None:
                nonlocal n_ok
                if outcome is None:
                    outcome = RunOutcome(task.key, "failed", one_line(error or "unknown error"))
                log.append(outcome.to_row())
                if outcome.status == "ok":
                    n_ok += 1
                else:
                    failures.append(outcome)
                bar.update(job, advance=1, ok=n_ok, failed=len(failures))

            if todo:
                if scheduler:
                    n = run_dask(
                        todo, runner, scheduler, record, key_of=lambda t: t.key.label().replace(" ", "_")
                    )
                    where = f"Dask cluster at {scheduler} ({n} workers)"
                else:
                    run_local(todo, runner, n_workers, record)
        dropped = log.dropped_lines
    _write_outputs(out, spec, reference)
    return SweepResult(
        out_dir=out,
        n_planned=len(tasks),
        n_skipped=len(tasks) - len(todo),
        n_ok=n_ok,
        n_failed=len(failures),
        wall_time_s=time.perf_counter() - t0,
        where=where,
        failures=tuple(failures),
        dropped_lines=dropped,
    )


def _write_outputs(out: Path, spec: SweepSpec, reference: str | None) -> None:
    """``stats.csv`` and ``distributions.png`` from ``runs.csv`` (both atomically)."""
    from ecodrive.atomic import atomic_open
    from ecodrive.report.stats import compute_stats
    from ecodrive.report.sweep_figure import plot_distributions

    stats = compute_stats(out / RUNS_CSV, reference, EXTRA_PAIRS)
    with atomic_open(out / STATS_CSV, "w") as fh:
        stats.to_csv(fh, index=False, lineterminator="\n")
    plot_distributions(
        out / RUNS_CSV,
        out / FIGURE_PNG,
        reference,
        EXTRA_PAIRS,
        title=f"Sweep of {spec.scenario.name} on the {spec.backend} backend",
    )


# --- command line -------------------------------------------------------------------------------------------


def _arg_type(fn: Callable[[str], Any]) -> Callable[[str], Any]:
    """An argparse type from a function that raises ``UsageError`` or ``ValueError``."""

    def parse(text: str) -> Any:
        try:
            return fn(text)
        except (UsageError, ValueError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = getattr(fn, "__name__", "value")
    return parse


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise ValueError(f"{text!r} must be a positive integer")
    return value


def _seed0(text: str) -> int:
    value = int(text)
    if not 0 <= value < 2**31:
        raise ValueError(f"{text!r} must be in 0..2147483647")
    return value


def _case_list(text: str) -> tuple[str, ...]:
    from ecodrive.cases import get_case

    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise UsageError("expected a comma-separated list of case names or numbers")
    return tuple(dict.fromkeys(get_case(n).name for n in names))


def _case_name(text: str) -> str:
    from ecodrive.cases import get_case

    return get_case(text).name


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``ecodrive sweep`` to ``parser`` (and set ``func`` to :func:`sweep_command`)."""
    parser.add_argument("scenario", help="built-in scenario name (e.g. arlington) or path to a TOML file")
    parser.add_argument(
        "--cases",
        type=_arg_type(_case_list),
        required=True,
        help="comma-separated case names or numbers, e.g. acc,cacc,eco-cacc or 3,4,5",
    )
    parser.add_argument(
        "--seeds",
        type=_arg_type(_positive_int),
        required=True,
        help="number of traffic seeds per case and level",
    )
    parser.add_argument(
        "--out",
        type=Path,
        required=True,
        help="output folder (runs.csv, stats.csv, distributions.png); resumed",
    )
    parser.add_argument(
        "--workers",
        type=_arg_type(_positive_int),
        default=None,
        help=f"local worker processes (default: the number of cores, {default_workers()} here)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the Dask distributed cluster whose scheduler is at ADDRESS (e.g. tcp://host:8786)",
    )
    parser.add_argument(
        "--demand",
        type=_arg_type(lambda t: parse_range(t, "--demand", DEMAND_BOUNDS_VEH_PER_HOUR)),
        default=None,
        metavar="LO:HI:STEP",
        help="arterial demand levels [veh/h]; cross traffic scales in proportion (see --keep-cross-traffic)",
    )
    parser.add_argument(
        "--offset-shift",
        type=_arg_type(lambda t: parse_range(t, "--offset-shift", SHIFT_BOUNDS_S)),
        default=None,
        metavar="LO:HI:STEP",
        help="shifts added to every signal offset [s] (modulo each cycle); negative: --offset-shift=-30:30:10",
    )
    parser.add_argument(
        "--erratic",
        type=_arg_type(lambda t: parse_range(t, "--erratic", ERRATIC_BOUNDS)),
        default=None,
        metavar="LO:HI:STEP",
        help="shares of erratic drivers in the traffic [-]",
    )
    parser.add_argument("--backend", choices=["sumo", "kinematic"], default="sumo", help="simulation backend")
    parser.add_argument(
        "--seed0",
        type=_arg_type(_seed0),
        default=None,
        help="first seed (default: the scenario's traffic seed, or 0 without traffic)",
    )
    parser.add_argument(
        "--keep-cross-traffic",
        action="store_true",
        help="with --demand, keep the scenario's cross-street flow instead of scaling it",
    )
    parser.add_argument(
        "--reference",
        type=_arg_type(_case_name),
        default=DEFAULT_REFERENCE,
        help=f"reference case of the paired fuel reductions (default {DEFAULT_REFERENCE}, the paper's case 3)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(func=sweep_command)


def spec_from_args(args: argparse.Namespace) -> SweepSpec:
    """The :class:`SweepSpec` of parsed ``ecodrive sweep`` arguments (loads the scenario)."""
    from ecodrive.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    seed0 = args.seed0
    if seed0 is None:
        seed0 = scenario.traffic.seed if scenario.traffic is not None else 0
    if seed0 + args.seeds - 1 >= 2**31:
        raise UsageError(f"--seed0 {seed0} + --seeds {args.seeds} goes past the largest seed 2147483647")
    return SweepSpec(
        scenario=scenario,
        cases=tuple(args.cases),
        seeds=tuple(range(seed0, seed0 + args.seeds)),
        backend=args.backend,
        demand_veh_per_hour=args.demand,
        erratic_share=args.erratic,
        offset_shift_s=args.offset_shift,
        scale_cross_traffic=not args.keep_cross_traffic,
    )


def sweep_command(args: argparse.Namespace) -> int:
    """``ecodrive sweep``: run the sweep, print a summary line; 1 if any run failed, else 0.

    Raises ``UsageError``/``ScenarioError`` for bad input (the CLI maps them to exit code 2).
    """
    spec = spec_from_args(args)
    result = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        reference=args.reference,
        progress=not args.no_progress,
    )
    if result.dropped_lines:
        print(
            f"ecodrive sweep: dropped {result.dropped_lines} partial line(s) of {result.runs_csv} "
            "(an interrupted sweep); their runs were redone",
            file=sys.stderr,
        )
    for outcome in result.failures[:MAX_FAILURES_SHOWN]:
        print(f"ecodrive sweep: failed: {outcome.key.label()}: {outcome.error}", file=sys.stderr)
    if len(result.failures) > MAX_FAILURES_SHOWN:
        print(
            f"ecodrive sweep: ... and {len(result.failures) - MAX_FAILURES_SHOWN} more (see runs.csv)",
            file=sys.stderr,
        )
    print(
        f"sweep {spec.scenario.name} ({spec.backend}): {result.n_planned} runs, {result.n_skipped} already done, "
        f"{result.n_ok} ok, {result.n_failed} failed in {result.wall_time_s:.1f} s on {result.where}; "
        f"wrote {result.runs_csv}, {result.stats_csv} and {result.figure_png}"
    )
    return 1 if result.n_failed else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ecodrive sweep`` on its own (``python -m ecodrive.experiments.sweep ...``), with the CLI's exit codes."""
    from ecodrive.errors import EcodriveError

    parser = argparse.ArgumentParser(
        prog="ecodrive sweep", description="Monte Carlo sweep of cases over seeds."
    )
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return sweep_command(args)
    except EcodriveError as exc:
        print(f"ecodrive: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("ecodrive: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
