"""The experiment engine: runs :class:`~ecodrive.experiments.tasks.RunTask` s, each in its own process, with one
failure policy and one progress display.

:func:`execute` is what the study (:mod:`~ecodrive.experiments.reproduce`), the sweeps
(:mod:`~ecodrive.experiments.sweep`), the fault matrix and the soak (:mod:`~ecodrive.experiments.faults`) run
their tasks with. Every run executes in a fresh spawned process of the local pool
(:func:`~ecodrive.experiments.executors.run_local`) or as a task on a Dask cluster
(:func:`~ecodrive.experiments.executors.run_dask`, ``scheduler``). The worker function :func:`run_task` imports
the runner, and through it libsumo, only inside the worker: the parent never imports SUMO.

Failure policy. A run that raises, whose worker runs other code than the planner's (code fingerprint), or whose
process dies, becomes a :class:`RunOutcome` with status ``failed`` and a one-line message; the other runs go on.
The experiment decides what a failure means for its exit code (every command exits 1 when a run failed).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal

from ecodrive.errors import UsageError
from ecodrive.experiments.executors import run_dask, run_local
from ecodrive.experiments.runlog import one_line
from ecodrive.experiments.tasks import RunTask
from ecodrive.provenance import code_fingerprint

if TYPE_CHECKING:
    from ecodrive.sim.runner import RunResult

IDENTITY_COLUMNS: tuple[str, ...] = (
    "case",
    "tag",
    "seed",
    "demand_veh_per_hour",
    "erratic_share",
    "offset_shift_s",
    "backend",
)
"""The columns :func:`row_of` fills from the task (the experiments keep the ones their files have)."""
MAX_FAILURES_SHOWN = 10
"""How many failed runs a command lists on stderr."""

_SUMO_LOCK = threading.Lock()
"""libsumo holds one simulation per process: a Dask worker with several threads runs its SUMO runs one at a time."""


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class RunOutcome:
    """What a run gives back."""

    status: Literal["ok", "failed"]
    """Whether the run completed."""
    error: str = ""
    """The error message of a failed run (one line)."""
    metrics: dict[str, Any] = field(default_factory=dict)
    """The scalar entries of the run's summary (``ecodrive.report.metrics``); empty for a failed run."""
    wall_time_s: float = math.nan
    """Wall time of the run in its worker [s]."""
    result: RunResult | None = None
    """The whole result, for a task with ``keep_result``."""

    @property
    def ok(self) -> bool:
        """Whether the run completed."""
        return self.status == "ok"


def scalars(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The scalar entries of a run's summary (numbers, strings, booleans, ``None``)."""
    return {k: v for k, v in summary.items() if v is None or isinstance(v, bool | int | float | str)}


def run_task(task: RunTask) -> RunOutcome:
    """Run one task (the worker function). Never raises: an exception becomes a failed outcome.

    Imports the runner (and so libsumo) here, in the worker process.
    """
    t0 = time.perf_counter()
    worker_code = code_fingerprint()
    if task.code_fingerprint is not None and task.code_fingerprint != worker_code:
        return RunOutcome(
            "failed",
            f"ecodrive's code in this worker ({worker_code}) is not the experiment's ({task.code_fingerprint}): "
            "it changed since the experiment started, or the worker has another version installed",
            wall_time_s=time.perf_counter() - t0,
        )
    try:
        from ecodrive.cases import get_case
        from ecodrive.sim.runner import run_case

        v = task.variations
        guard = _SUMO_LOCK if task.backend == "sumo" else contextlib.nullcontext()
        with guard:
            result = run_case(
                task.scenario,
                get_case(task.case),
                backend=task.backend,
                seed=task.seed,
                v2v_channel=v.v2v_channel,
                spat_faults=v.spat_faults,
                glosa=v.glosa,
            )
        kept = result if task.keep_result else None
        return RunOutcome("ok", "", scalars(result.summary), time.perf_counter() - t0, kept)
    except Exception as exc:
        return RunOutcome("failed", one_line(f"{type(exc).__name__}: {exc}"), {}, time.perf_counter() - t0)


def row_of(task: RunTask, outcome: RunOutcome) -> dict[str, Any]:
    """One row of a run's log: the summary's scalars, then the task's identity (:data:`IDENTITY_COLUMNS`), the
    status, the error and the run's wall time [s]."""
    wall = round(outcome.wall_time_s, 3) if math.isfinite(outcome.wall_time_s) else None
    return {
        **outcome.metrics,
        "case": task.case,
        "tag": task.tag,
        "seed": task.seed,
        "demand_veh_per_hour": task.demand_veh_per_hour,
        "erratic_share": task.erratic_share,
        "offset_shift_s": task.offset_shift_s,
        "backend": task.backend,
        "status": outcome.status,
        "error": outcome.error,
        "wall_time_s": wall,
    }


Note = Callable[[RunTask, RunOutcome], str | None]
"""What to say about a completed run on the progress display (e.g. a safety violation), or ``None``."""


class RunProgress:
    """The progress display of every experiment: a rich bar on stderr (runs done, ok, failed, elapsed,
    remaining), and one line per failed run (and per run ``note`` has something to say about)."""

    def __init__(self, description: str, total: int, enabled: bool = True, note: Note | None = None) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("ok [green]{task.fields[ok]}[/] failed [red]{task.fields[failed]}[/]"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            disable=not enabled,
        )
        self._job = self._bar.add_task(description, total=total, ok=0, failed=0)
        self._enabled = enabled
        self._note = note
        self.n_ok = 0
        self.n_failed = 0

    def __enter__(self) -> RunProgress:
        self._bar.start()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._bar.stop()

    def done(self, task: RunTask, outcome: RunOutcome) -> None:
        """Count a finished run."""
        if outcome.ok:
            self.n_ok += 1
        else:
            self.n_failed += 1
        said = (
            f"failed: {outcome.error}"
            if not outcome.ok
            else (self._note(task, outcome) if self._note else None)
        )
        if said and self._enabled:
            self._bar.console.print(f"{task.label()}: {said}", markup=False, highlight=False)
        self._bar.update(self._job, advance=1, ok=self.n_ok, failed=self.n_failed)


@dataclass(frozen=True)
class Execution:
    """What :func:`execute` did."""

    outcomes: tuple[RunOutcome, ...]
    """One outcome per task, in the tasks' order."""
    where: str
    """Where the runs executed, e.g. ``"2 local processes"``."""
    wall_time_s: float
    """Wall time of the runs [s]."""

    @property
    def n_ok(self) -> int:
        """Runs that completed."""
        return sum(o.ok for o in self.outcomes)

    @property
    def n_failed(self) -> int:
        """Runs that failed."""
        return sum(not o.ok for o in self.outcomes)


def execute(
    tasks: Iterable[RunTask],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    description: str = "runs",
    progress: bool = True,
    note: Note | None = None,
    on_outcome: Callable[[RunTask, RunOutcome], None] | None = None,
    runner: Callable[[RunTask], RunOutcome] = run_task,
) -> Execution:
    """Run every task: ``workers`` local processes (default: the number of cores), or on the Dask cluster whose
    scheduler is at ``scheduler``.

    ``on_outcome(task, outcome)`` is called in the parent as each run finishes (in completion order), e.g. to
    append it to a :class:`~ecodrive.experiments.runlog.RunLog`. ``runner`` is the worker function (a
    module-level function, importable in the workers; :func:`run_task` unless testing). Raises ``UsageError``
    for ``workers < 1`` and ``SimulationError`` if the scheduler cannot be reached; a run's failure never raises.
    """
    t0 = time.perf_counter()
    todo = list(tasks)
    n_workers = default_workers() if workers is None else int(workers)
    if n_workers < 1:
        raise UsageError(f"--workers must be at least 1 (got {n_workers})")
    positions: dict[int, list[int]] = {}
    for i, task in enumerate(todo):
        positions.setdefault(id(task), []).append(i)
    outcomes: list[RunOutcome | None] = [None] * len(todo)
    n_local = min(n_workers, max(len(todo), 1))
    where = f"Dask cluster at {scheduler}" if scheduler else f"{n_local} local process{'es' * (n_local != 1)}"
    with RunProgress(description, len(todo), progress, note) as shown:

        def record(task: RunTask, outcome: RunOutcome | None, error: str | None) -> None:
            if outcome is None:
                outcome = RunOutcome("failed", one_line(error or "unknown error"))
            outcomes[positions[id(task)].pop(0)] = outcome
            if on_outcome is not None:
                on_outcome(task, outcome)
            shown.done(task, outcome)

        if todo and scheduler:
            n = run_dask(todo, runner, scheduler, record, key_of=lambda t: t.label().replace(" ", "_"))
            where = f"Dask cluster at {scheduler} ({n} workers)"
        elif todo:
            run_local(todo, runner, n_workers, record)
    done = tuple(o if o is not None else RunOutcome("failed", "the run did not report") for o in outcomes)
    return Execution(done, where, time.perf_counter() - t0)


def report_failures(prog: str, failed: Iterable[tuple[RunTask, RunOutcome]], where: str = "") -> None:
    """List up to :data:`MAX_FAILURES_SHOWN` failed runs on stderr, one line each (``PROG: failed: RUN: ERROR``)."""
    failed = list(failed)
    for task, outcome in failed[:MAX_FAILURES_SHOWN]:
        print(f"{prog}: failed: {task.label()}: {outcome.error}", file=sys.stderr)
    if len(failed) > MAX_FAILURES_SHOWN:
        more = f" (see {where})" if where else ""
        print(f"{prog}: ... and {len(failed) - MAX_FAILURES_SHOWN} more{more}", file=sys.stderr)
