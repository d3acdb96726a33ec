"""The one task type of every experiment (the study, the sweeps, the fault matrix, the soak) and the one way to
vary a scenario.

A :class:`RunTask` is one run: a scenario, a case, a seed, the backend and the :class:`Variations` it runs
under. Build it with :func:`make_task`, which applies the scenario-level variations through
:func:`vary_scenario` (the scenario is validated again, so a bad level is refused before anything runs); the
run-level variations (V2V channel, SPaT faults, GLOSA options) are passed to the runner when the task runs
(:func:`ecodrive.experiments.engine.run_task`).

Scenario-level variations:

- Demand: ``traffic.arterial_veh_per_hour`` is set to the level; the cross-street flow is scaled in proportion
  (same ratio of cross to arterial traffic as the scenario, capped at the schema's 1,500 veh/h), or kept as it is
  with ``scale_cross_traffic=False``.
- Erratic share: ``traffic.erratic_share`` is set to the level.
- Offset shift: ``shift`` seconds are added to every signal's ``offset_s``, modulo its cycle. With a common shift
  the signals keep their coordination with one another and move with respect to the ego's departure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from ecodrive.errors import ScenarioError, UsageError

if TYPE_CHECKING:  # the scenario models (pydantic) and the V2X types load when tasks are made
    from ecodrive.cases import GlosaOptions
    from ecodrive.scenario import Scenario
    from ecodrive.sim.v2x import SpatFaults, V2VChannelParams

Backend = Literal["sumo", "kinematic"]
BACKENDS: tuple[str, ...] = ("sumo", "kinematic")
"""The simulation backends a task may name."""
MAX_CROSS_VEH_PER_HOUR = 1500.0
"""Upper bound of ``traffic.cross_veh_per_hour`` in the scenario schema; scaled cross flows are capped here [veh/h]."""
LEVEL_DIGITS = 9
"""Levels are rounded to this many decimals, so that ``0:0.3:0.1`` gives 0.3 and not 0.30000000000000004."""
MAX_LEVELS = 1000
"""Largest number of values a range may expand to (a typo guard) [-]."""
DEMAND_BOUNDS_VEH_PER_HOUR = (0.0, 3000.0)
"""Allowed arterial demand levels (the scenario schema's bounds) [veh/h]."""
ERRATIC_BOUNDS = (0.0, 1.0)
"""Allowed erratic shares [-]."""
SHIFT_BOUNDS_S = (-3600.0, 3600.0)
"""Allowed signal-offset shifts (applied modulo each cycle, so larger values add nothing) [s]."""


def canon(value: float) -> float:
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
        values: tuple[float, ...] = (canon(numbers[0]),)
    else:
        lo, hi, step = numbers
        if step <= 0:
            raise UsageError(f"{name} {text!r}: STEP must be positive")
        if hi < lo:
            raise UsageError(f"{name} {text!r}: HI must not be below LO")
        count = math.floor((hi - lo) / step + 1e-9) + 1
        if count > MAX_LEVELS:
            raise UsageError(f"{name} {text!r}: {count} values, more than {MAX_LEVELS}")
        values = tuple(dict.fromkeys(canon(lo + i * step) for i in range(count)))
    if bounds is not None:
        for v in values:
            if not bounds[0] <= v <= bounds[1]:
                raise UsageError(f"{name} {text!r}: {v:g} is outside [{bounds[0]:g}, {bounds[1]:g}]")
    return values


@dataclass(frozen=True)
class Variations:
    """What a run changes with respect to its scenario and its case's nominal conditions (``None``: nothing)."""

    demand_veh_per_hour: float | None = None
    """Arterial demand [veh/h], or ``None`` for the scenario's."""
    erratic_share: float | None = None
    """Share of erratic drivers [-], or ``None`` for the scenario's."""
    offset_shift_s: float | None = None
    """Shift added to every signal offset [s], or ``None`` for none."""
    scale_cross_traffic: bool = True
    """With a demand level, scale the cross-street flow in proportion (else keep the scenario's)."""
    v2v_channel: V2VChannelParams | None = None
    """The V2V channel, or ``None`` for the nominal one (100 ms latency, no loss)."""
    spat_faults: SpatFaults | None = None
    """SPaT faults, or ``None`` for none."""
    glosa: GlosaOptions | None = None
    """GLOSA options of a case driven with SUMO's GLOSA device, or ``None`` for the case's."""


def vary_scenario(
    scenario: Scenario,
    *,
    demand_veh_per_hour: float | None = None,
    erratic_share: float | None = None,
    offset_shift_s: float | None = None,
    scale_cross_traffic: bool = True,
) -> Scenario:
    """A copy of ``scenario`` at the given levels (``None`` leaves a level as it is), validated again by
    :func:`ecodrive.scenario.scenario_from_dict`.

    See the module docstring for how each level is applied. Raises ``UsageError`` if a traffic level is asked of
    a scenario without traffic, ``ScenarioError`` (naming the key and the reason) if the result is not a valid
    scenario, e.g. a demand above the schema's 3,000 veh/h or an erratic share above 1.
    """
    from ecodrive.scenario import scenario_from_dict

    if demand_veh_per_hour is None and erratic_share is None and not offset_shift_s:
        return scenario
    data = scenario.model_dump(mode="python")
    if demand_veh_per_hour is not None or erratic_share is not None:
        if scenario.traffic is None:
            raise UsageError(f"scenario {scenario.name!r} has no [traffic] table: cannot vary its demand")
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
    if offset_shift_s:
        signals = []
        for sig in data["route"]["signals"]:
            cycle = float(sig["cycle_s"])
            offset = round((float(sig["offset_s"]) + float(offset_shift_s)) % cycle, LEVEL_DIGITS)
            signals.append({**sig, "offset_s": 0.0 if offset >= cycle else offset + 0.0})
        data["route"] = {**data["route"], "signals": signals}
    return scenario_from_dict(data, scenario.source)


@dataclass(frozen=True)
class RunTask:
    """One run of an experiment (picklable: it goes to a worker process or a Dask worker)."""

    scenario: Scenario
    """The scenario the run uses: the experiment's, at the variations' levels (see :func:`make_task`)."""
    case: str
    """Case registry name (``ecodrive.cases``)."""
    seed: int
    """Traffic and SUMO seed (also the seed of the V2V and SPaT loss draws)."""
    backend: Backend
    """Simulation backend."""
    variations: Variations = Variations()
    """What the run varies."""
    tag: str = ""
    """What the experiment calls the run beyond its case and levels: a study row, a fault condition."""
    keep_result: bool = False
    """Send the whole result (trace included) back, not only the summary's scalars (the study's figures)."""
    code_fingerprint: str | None = None
    """The planner's :func:`ecodrive.provenance.code_fingerprint`: a worker running other code refuses the run."""

    @property
    def demand_veh_per_hour(self) -> float | None:
        """The run's arterial demand level [veh/h], ``None`` when not varied."""
        return self.variations.demand_veh_per_hour

    @property
    def erratic_share(self) -> float | None:
        """The run's erratic share [-], ``None`` when not varied."""
        return self.variations.erratic_share

    @property
    def offset_shift_s(self) -> float | None:
        """The run's signal-offset shift [s], ``None`` when not varied."""
        return self.variations.offset_shift_s

    def label(self) -> str:
        """A short human-readable identity, e.g. ``acc seed=3 demand=600`` or ``cacc v2x-down seed=2``."""
        parts = [self.case, *([self.tag] if self.tag and self.tag != self.case else []), f"seed={self.seed}"]
        for name, value in (
            ("demand", self.demand_veh_per_hour),
            ("erratic", self.erratic_share),
            ("shift", self.offset_shift_s),
        ):
            if value is not None:
                parts.append(f"{name}={value:g}")
        return " ".join(parts)


def make_task(
    scenario: Scenario,
    case: str,
    seed: int,
    backend: str,
    variations: Variations = Variations(),
    *,
    tag: str = "",
    keep_result: bool = False,
    varied: dict[tuple[float | None, float | None, float | None, bool], Scenario] | None = None,
) -> RunTask:
    """The task of one run of ``case`` on ``scenario`` under ``variations``.

    The case is looked up (a name or a number), the scenario varied and validated with :func:`vary_scenario`
    (pass the same ``varied`` dict to every call of one plan to build each level's scenario once). Raises
    ``UsageError`` for an unknown case or backend and for a level that makes the scenario invalid.
    """
    from ecodrive.cases import get_case
    from ecodrive.provenance import code_fingerprint
    from ecodrive.sim.runner import scenario_mode_settings

    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    v = variations
    levels = (v.demand_veh_per_hour, v.erratic_share, v.offset_shift_s, v.scale_cross_traffic)
    cache = varied if varied is not None else {}
    name = get_case(case).name
    if levels not in cache:
        scenario_mode_settings(scenario)  # the modes' parameters are checked before anything runs
        try:
            cache[levels] = vary_scenario(
                scenario,
                demand_veh_per_hour=v.demand_veh_per_hour,
                erratic_share=v.erratic_share,
                offset_shift_s=v.offset_shift_s,
                scale_cross_traffic=v.scale_cross_traffic,
            )
        except ScenarioError as exc:
            what = RunTask(scenario, name, int(seed), backend, v, tag).label()  # type: ignore[arg-type]
            raise UsageError(f"{what}: the varied scenario is invalid: {exc}") from None
    return RunTask(
        cache[levels],
        name,
        int(seed),
        backend,
        v,
        tag,
        keep_result,
        code_fingerprint(),  # type: ignore[arg-type]
    )
