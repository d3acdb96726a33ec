"""Monte Carlo sweeps: many runs of the study's cases over traffic seeds and swept levels, with resume and statistics.

The run list is the product of the cases, the seeds ``seed0 .. seed0 + N - 1`` and, when swept, the levels of
arterial demand, erratic-driver share and a shift of every signal offset (applied by
:func:`ecodrive.experiments.tasks.vary_scenario`). A run is identified by its :class:`RunKey`
``(case, seed, demand, erratic, shift)``; a level that is not swept is left empty.

The runs are the engine's tasks (:func:`plan_runs`) and execute through :func:`ecodrive.experiments.engine.execute`
(a local pool of spawned processes, or a Dask cluster with ``scheduler``). Each finished run is appended at once
to ``OUT/runs.csv`` (flushed and fsync'ed, see :mod:`ecodrive.experiments.runlog`); a sweep started again on the
same folder skips the keys already there with status ``ok`` and redoes the others, so an interrupted sweep
resumes where it stopped. A run that raises, or whose process dies, is recorded as ``failed`` with its message and
the sweep goes on. At the end ``OUT/stats.csv`` (:func:`~ecodrive.report.stats.compute_stats`, recomputable
from ``runs.csv`` alone) and ``OUT/distributions.png`` are written atomically.

``OUT/sweep.json`` records what must not change between a sweep and its resumption: the scenario (by
fingerprint), the backend, the cross-traffic rule and ecodrive's code (by fingerprint). Cases, seeds and levels
may be added: the new keys run, the old ones are reused.

The command line (``ecodrive sweep``) is in :mod:`ecodrive.cli`.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ecodrive.cases import DEFAULT_REFERENCE
from ecodrive.errors import UsageError
from ecodrive.experiments.engine import RunOutcome, execute, row_of, run_task
from ecodrive.experiments.runlog import RunLog
from ecodrive.experiments.tasks import Backend, RunTask, Variations, canon, make_task
from ecodrive.provenance import code_fingerprint
from ecodrive.report.stats import EXTRA_PAIRS, KEY_COLUMNS

if TYPE_CHECKING:  # the scenario models (pydantic) load when a sweep starts: the CLI's parser stays light
    from ecodrive.scenario import Scenario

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
"""File name of the sweep's invariants (scenario fingerprint, backend, cross-traffic rule, code fingerprint)."""
MAX_SEED = 2**31 - 1
"""The largest traffic seed (the scenario schema's bound) [-]."""


def sweep_seeds(scenario: Scenario, n_seeds: int, seed0: int | None = None) -> tuple[int, ...]:
    """``n_seeds`` consecutive seeds from ``seed0`` (default: the scenario's traffic seed, or
    :data:`~ecodrive.defaults.DEFAULT_SEED` without traffic). Raises ``UsageError`` past :data:`MAX_SEED`."""
    first = scenario.default_seed() if seed0 is None else int(seed0)
    if n_seeds < 1:
        raise UsageError(f"--seeds must be at least 1 (got {n_seeds})")
    if first < 0 or first + n_seeds - 1 > MAX_SEED:
        raise UsageError(f"--seed0 {first} + --seeds {n_seeds} goes past the largest seed {MAX_SEED}")
    return tuple(range(first, first + n_seeds))


@dataclass(frozen=True)
class RunKey:
    """The identity of one run of a sweep (the columns :data:`~ecodrive.report.stats.KEY_COLUMNS`)."""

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

    @classmethod
    def of(cls, task: RunTask) -> RunKey:
        """The key of a sweep's task."""
        return cls(task.case, task.seed, task.demand_veh_per_hour, task.erratic_share, task.offset_shift_s)

    @classmethod
    def from_row(cls, row: Mapping[str, str]) -> RunKey:
        """The key of a ``runs.csv`` row (as text). Raises ``ValueError`` for a malformed one."""

        def level(name: str) -> float | None:
            text = (row.get(name) or "").strip()
            return None if text == "" else canon(float(text))

        return cls(
            case=row["case"],
            seed=int(float(row["seed"])),
            demand_veh_per_hour=level("demand_veh_per_hour"),
            erratic_share=level("erratic_share"),
            offset_shift_s=level("offset_shift_s"),
        )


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


def plan_runs(spec: SweepSpec) -> list[RunTask]:
    """The sweep's tasks (validates the spec; each level's scenario is built and validated once), ordered by
    level, then seed, then case (so paired runs finish close together)."""
    spec.validate()
    cases = spec.case_names()
    varied: dict = {}  # type: ignore[type-arg]
    return [
        make_task(
            spec.scenario,
            case,
            seed,
            spec.backend,
            Variations(d, e, sh, spec.scale_cross_traffic),
            varied=varied,
        )
        for d in spec.demand_veh_per_hour or (None,)
        for e in spec.erratic_share or (None,)
        for sh in spec.offset_shift_s or (None,)
        for seed in spec.seeds
        for case in cases
    ]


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
    failures: tuple[tuple[RunTask, RunOutcome], ...] = ()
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
    ``reference`` is the reference case of the paired reductions. ``runner`` is the worker function (see
    :func:`ecodrive.experiments.engine.execute`).
    """
    t0 = time.perf_counter()
    tasks = plan_runs(spec)
    if workers is not None and workers < 1:
        raise UsageError(f"--workers must be at least 1 (got {workers})")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    _check_invariants(out, spec)
    failures: list[tuple[RunTask, RunOutcome]] = []
    with RunLog.open(out / RUNS_CSV, RUN_COLUMNS, REQUIRED_COLUMNS) as log:
        done: set[RunKey] = set()
        for row in log.rows:
            if row.get("status") == "ok":
                with contextlib.suppress(KeyError, ValueError):
                    done.add(RunKey.from_row(row))
        todo = [t for t in tasks if RunKey.of(t) not in done]

        def record(task: RunTask, outcome: RunOutcome) -> None:
            log.append(row_of(task, outcome))
            if not outcome.ok:
                failures.append((task, outcome))

        ran = execute(
            todo,
            workers=workers,
            scheduler=scheduler,
            description=f"sweep {spec.scenario.name} ({spec.backend})",
            progress=progress,
            on_outcome=record,
            runner=runner,
        )
        dropped = log.dropped_lines
    _write_outputs(out, spec, reference)
    return SweepResult(
        out_dir=out,
        n_planned=len(tasks),
        n_skipped=len(tasks) - len(todo),
        n_ok=ran.n_ok,
        n_failed=ran.n_failed,
        wall_time_s=time.perf_counter() - t0,
        where=ran.where,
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
