"""Scenario files: TOML -> validated, frozen objects.

Every error raised here is a :class:`~ecodrive.errors.ScenarioError` that names the file, the key (a dotted path such as
``route.signals[2].green_s``) and the reason. The keys and their meaning are documented in ``docs/scenarios.md``.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ecodrive.defaults import (
    COMFORT_ACCEL_MPS2,
    COMFORT_DECEL_MPS2,
    DEFAULT_SEED,
    DEFAULT_TIME_WEIGHT_G_PER_S,
    JERK_LIMIT_MPS3,
)
from ecodrive.errors import ScenarioError
from ecodrive.units import KMH_TO_MPS, MPH_TO_MPS

MIN_INTERSECTION_SPACING_M = 50.0
"""Minimum distance between two intersections (signals or STOP signs) on the route [m]."""
MAX_SPEED_LIMIT_MPS = 40.0
"""Largest speed limit accepted (about 89 mph); anything above is treated as a typo [m/s]."""
MAX_GRADE = 0.15
"""Largest absolute segment grade accepted (15 %); steeper is not a road a car can follow."""
SIMULATION_STEP_S = 0.1
"""The simulation step of every backend (``RunSpec.step_length_s``): the controller's period is a multiple of it [s]."""
DEFAULT_CONTROL_PERIOD_S = 0.1
"""Default period of the controller (``[controller] control_period_s``): one call per simulation step [s]."""
PERIOD_TOLERANCE_S = 1e-9
"""How far a control period may be from a whole number of simulation steps [s]."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class SegmentSpec(_Model):
    """One stretch of the route with a single speed limit and a linear elevation change."""

    length_m: float = Field(gt=0, le=100_000, description="Length of the segment [m].")
    speed_limit_mph: float | None = Field(default=None, gt=0, description="Speed limit [mph].")
    speed_limit_kmh: float | None = Field(default=None, gt=0, description="Speed limit [km/h].")
    end_elevation_m: float | None = Field(
        default=None, ge=-500, le=9000, description="Elevation at the segment's end [m]; default flat."
    )

    @model_validator(mode="after")
    def _one_speed_limit(self) -> SegmentSpec:
        if (self.speed_limit_mph is None) == (self.speed_limit_kmh is None):
            raise ValueError("give exactly one of speed_limit_mph / speed_limit_kmh")
        if self.speed_limit_mps > MAX_SPEED_LIMIT_MPS:
            raise ValueError(f"speed limit {self.speed_limit_mps:.1f} m/s is above {MAX_SPEED_LIMIT_MPS} m/s")
        return self

    @property
    def speed_limit_mps(self) -> float:
        """Speed limit [m/s]."""
        if self.speed_limit_mph is not None:
            return self.speed_limit_mph * MPH_TO_MPS
        assert self.speed_limit_kmh is not None
        return self.speed_limit_kmh * KMH_TO_MPS


class SignalSpec(_Model):
    """A fixed-time traffic light: green, then yellow, then red for the route's direction."""

    position_m: float = Field(gt=0, description="Stop-line position along the route [m].")
    cycle_s: float = Field(gt=0, le=600, description="Cycle length [s].")
    green_s: float = Field(gt=0, description="Green time for the route's direction [s].")
    yellow_s: float = Field(ge=0, le=10, description="Yellow time after green [s].")
    offset_s: float = Field(default=0.0, ge=0, description="Time after t = 0 at which green begins [s].")
    id: str | None = Field(default=None, min_length=1, max_length=40, pattern=r"^[A-Za-z0-9_\-]+$")

    @model_validator(mode="after")
    def _timing(self) -> SignalSpec:
        if self.green_s + self.yellow_s >= self.cycle_s:
            raise ValueError(
                f"green_s + yellow_s = {self.green_s + self.yellow_s:g} s must be below cycle_s = {self.cycle_s:g} s"
            )
        if self.offset_s >= self.cycle_s:
            raise ValueError(f"offset_s = {self.offset_s:g} s must be below cycle_s = {self.cycle_s:g} s")
        return self


class StopSignSpec(_Model):
    """An all-way STOP sign, known to the ego from its map (electronic horizon)."""

    position_m: float = Field(gt=0, description="Stop-line position along the route [m].")
    id: str | None = Field(default=None, min_length=1, max_length=40, pattern=r"^[A-Za-z0-9_\-]+$")


class RouteSpec(_Model):
    """The arterial: segments, signals and STOP signs."""

    lanes_per_direction: int = Field(ge=1, le=4, description="Lanes in each direction.")
    start_elevation_m: float = Field(default=0.0, ge=-500, le=9000, description="Elevation at s = 0 [m].")
    segments: tuple[SegmentSpec, ...] = Field(min_length=1, max_length=1000, strict=False)
    signals: tuple[SignalSpec, ...] = Field(default=(), max_length=100, strict=False)
    stop_signs: tuple[StopSignSpec, ...] = Field(default=(), max_length=100, strict=False)


class TrafficSpec(_Model):
    """Background traffic, generated identically for every case with the same seed."""

    arterial_veh_per_hour: float = Field(ge=0, le=3000, description="Flow in each direction [veh/h].")
    cross_veh_per_hour: float = Field(
        default=0.0, ge=0, le=1500, description="Flow per cross approach [veh/h]."
    )
    v2v_share: float = Field(default=1.0, ge=0, le=1, description="Share of traffic equipped with V2V.")
    erratic_share: float = Field(default=0.0, ge=0, le=1, description="Share of erratic drivers.")
    seed: int = Field(
        default=DEFAULT_SEED, ge=0, le=2**31 - 1, description="Random seed of the demand and of SUMO."
    )


class EgoSpec(_Model):
    """The controlled vehicle."""

    depart_s: float = Field(default=0.0, ge=0, le=86_400, description="Entry time [s].")
    stop_sign_wait_s: float = Field(default=5.0, ge=0, le=120, description="Wait at a STOP sign [s].")
    lane_index: int = Field(default=0, ge=0, le=3, description="Start lane (0 = rightmost).")


class VehicleSpec(_Model):
    """The ego's vehicle: a preset name and optional parameter overrides (see ``ecodrive.vehicle.params``)."""

    model_config = ConfigDict(extra="allow", frozen=True, strict=True)
    preset: str = "midsize_sedan"


class ControllerSpec(_Model):
    """Parameters of the Eco-Cruise optimiser and the controller (all optional)."""

    ds_m: float = Field(default=2.0, gt=0, le=50, description="DP stage length [m].")
    dv_mps: float = Field(default=0.1, gt=0, le=2, description="DP speed resolution [m/s].")
    time_weight_g_per_s: float = Field(
        default=DEFAULT_TIME_WEIGHT_G_PER_S,
        ge=0,
        le=100,
        description="Time weight of the DP and the modes [g/s] (see ecodrive.optimize).",
    )
    comfort_accel_mps2: float = Field(
        default=COMFORT_ACCEL_MPS2, gt=0, le=5, description="Comfort acceleration [m/s^2]."
    )
    comfort_decel_mps2: float = Field(
        default=COMFORT_DECEL_MPS2, gt=0, le=8, description="Comfort deceleration [m/s^2]."
    )
    jerk_limit_mps3: float = Field(
        default=JERK_LIMIT_MPS3, gt=0, le=20, description="Comfort jerk limit [m/s^3]."
    )
    fuel_model: str = Field(default="paper", description="Fuel model used as the optimiser's cost.")
    control_period_s: float = Field(
        default=DEFAULT_CONTROL_PERIOD_S,
        gt=0,
        le=10,
        description="Period of the controller, a whole number of simulation steps [s].",
    )
    modes: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Parameters of the controller's modes: a table per mode (``[controller.modes.lane_change]``), "
        "checked against the modes' parameter classes when a run starts (see docs/scenarios.md).",
    )


class Scenario(_Model):
    """A validated scenario. Build it with :func:`load_scenario` or :func:`scenario_from_dict`."""

    name: str = Field(min_length=1, max_length=80, pattern=r"^[A-Za-z0-9_\-\.]+$")
    description: str = ""
    route: RouteSpec
    traffic: TrafficSpec | None = None
    ego: EgoSpec = EgoSpec()
    vehicle: VehicleSpec = VehicleSpec()
    controller: ControllerSpec = ControllerSpec()
    source: str = Field(default="<dict>", exclude=True)

    @property
    def length_m(self) -> float:
        """Total route length [m]."""
        return math.fsum(seg.length_m for seg in self.route.segments)

    def fingerprint(self) -> str:
        """A stable hash of the scenario's content (for caches); independent of the process.

        A control period at its default and an empty ``[controller.modes]`` are left out, so the scenarios written
        before those keys existed keep their fingerprint (and their cached SUMO networks and sweep folders)."""
        data = self.model_dump(mode="json")
        if self.controller.control_period_s == DEFAULT_CONTROL_PERIOD_S:
            del data["controller"]["control_period_s"]
        if not self.controller.modes:
            del data["controller"]["modes"]
        blob = json.dumps(data, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def default_seed(self) -> int:
        """The seed of a run that is given none: the traffic's, or :data:`~ecodrive.defaults.DEFAULT_SEED`."""
        return self.traffic.seed if self.traffic is not None else DEFAULT_SEED

    def with_traffic(self, traffic: TrafficSpec | None) -> Scenario:
        """A copy with another traffic table (``None`` removes the traffic)."""
        return self.model_copy(update={"traffic": traffic})

    def signal_ids(self) -> list[str]:
        """Signal ids, defaulting to ``tl1``, ``tl2``... in route order."""
        return [sig.id or f"tl{i + 1}" for i, sig in enumerate(self.route.signals)]

    def stop_sign_ids(self) -> list[str]:
        """STOP sign ids, defaulting to ``stop1``, ``stop2``... in route order."""
        return [st.id or f"stop{i + 1}" for i, st in enumerate(self.route.stop_signs)]


_TYPE_WORDS = {
    "float_type": "must be a number",
    "int_type": "must be an integer",
    "string_type": "must be a string",
    "bool_type": "must be true or false",
    "list_type": "must be an array",
    "tuple_type": "must be an array of tables",
    "model_type": "must be a table",
    "dict_type": "must be a table",
    "missing": "required key missing",
}


def _key_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith("function-") or str(part) in ("float", "int", "str"):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _fields_at(loc: tuple[Any, ...]) -> list[str]:
    """The allowed keys of the table that holds ``loc[-1]`` (for a "did you mean")."""
    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return []
        ann = field.annotation
        args = getattr(ann, "__args__", None) or ()
        candidates = [ann, *args]
        nxt = None
        for c in candidates:
            inner = getattr(c, "__args__", None) or ()
            for cand in (c, *inner):
                if isinstance(cand, type) and issubclass(cand, BaseModel):
                    nxt = cand
                    break
            if nxt:
                break
        if nxt is None:
            return []
        model = nxt
    return [k for k in model.model_fields if k != "source"]


def _error_from_pydantic(file: str, err: ValidationError) -> ScenarioError:
    errors = sorted(err.errors(), key=lambda e: e["type"] != "extra_forbidden")
    first = errors[0]
    loc = tuple(first["loc"])
    key = _key_path(loc)
    etype = first["type"]
    if etype == "extra_forbidden":
        allowed = _fields_at(loc)
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        hint = (
            f"; did you mean '{close[0]}'?"
            if close
            else (f"; allowed: {', '.join(allowed)}" if allowed else "")
        )
        return ScenarioError(file, key, f"unknown key{hint}")
    reason = _TYPE_WORDS.get(etype) or first["msg"].removeprefix("Value error, ")
    if etype in _TYPE_WORDS and etype != "missing":
        reason += f" (got {type(first.get('input')).__name__} {first.get('input')!r})"
    elif etype not in _TYPE_WORDS and not isinstance(first.get("input"), dict | list | tuple):
        reason = reason.replace("Input should be", "must be") + f" (got {first.get('input')!r})"
    return ScenarioError(file, key, reason)


def _check_layout(file: str, sc: Scenario) -> None:
    """Cross-field checks pydantic cannot express per field."""
    length = sc.length_m
    elev = sc.route.start_elevation_m
    for i, seg in enumerate(sc.route.segments):
        end = elev if seg.end_elevation_m is None else seg.end_elevation_m
        grade = (end - elev) / seg.length_m
        if abs(grade) > MAX_GRADE:
            raise ScenarioError(
                file,
                f"route.segments[{i}].end_elevation_m",
                f"grade {100 * grade:.1f} % exceeds +-{100 * MAX_GRADE:.0f} %",
            )
        elev = end
    points: list[tuple[float, str]] = []
    for kind, items in (("signals", sc.route.signals), ("stop_signs", sc.route.stop_signs)):
        for i, item in enumerate(items):
            key = f"route.{kind}[{i}].position_m"
            if not 0 < item.position_m < length:
                raise ScenarioError(
                    file, key, f"{item.position_m:g} m is outside the route (0, {length:g}) m"
                )
            points.append((item.position_m, key))
    points.sort()
    for (p0, k0), (p1, k1) in itertools.pairwise(points):
        if p1 - p0 < MIN_INTERSECTION_SPACING_M:
            raise ScenarioError(
                file, k1, f"{p1:g} m is within {MIN_INTERSECTION_SPACING_M:g} m of {k0} at {p0:g} m"
            )
    ids = sc.signal_ids() + sc.stop_sign_ids()
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise ScenarioError(file, "route.signals/stop_signs id", f"duplicate id {sorted(dup)[0]!r}")
    if sc.ego.lane_index >= sc.route.lanes_per_direction:
        raise ScenarioError(
            file,
            "ego.lane_index",
            f"{sc.ego.lane_index} but the route has {sc.route.lanes_per_direction} lanes",
        )
    from ecodrive.vehicle.params import validate_overrides

    extra = dict(sc.vehicle.model_extra or {})
    problem = validate_overrides(sc.vehicle.preset, extra)
    if problem is not None:
        key, reason = problem
        raise ScenarioError(file, f"vehicle.{key}", reason)
    brake = float(extra.get("max_brake_decel_mps2", 8.0))
    if sc.controller.comfort_decel_mps2 > brake:
        raise ScenarioError(
            file,
            "controller.comfort_decel_mps2",
            f"{sc.controller.comfort_decel_mps2:g} m/s^2 exceeds the vehicle's brake limit {brake:g} m/s^2",
        )
    period = sc.controller.control_period_s
    if control_steps(period, SIMULATION_STEP_S) is None:
        raise ScenarioError(
            file,
            "controller.control_period_s",
            f"{period:g} s is not a whole number of simulation steps of {SIMULATION_STEP_S:g} s "
            f"(e.g. {SIMULATION_STEP_S:g}, {2 * SIMULATION_STEP_S:g}, {3 * SIMULATION_STEP_S:g} s)",
        )
    from ecodrive.vehicle.fuel import FUEL_MODELS

    if sc.controller.fuel_model not in FUEL_MODELS:
        close = difflib.get_close_matches(sc.controller.fuel_model, list(FUEL_MODELS), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else f"; known: {', '.join(FUEL_MODELS)}"
        raise ScenarioError(
            file, "controller.fuel_model", f"unknown fuel model {sc.controller.fuel_model!r}{hint}"
        )


def control_steps(control_period_s: float, step_length_s: float) -> int | None:
    """How many simulation steps of ``step_length_s`` make one control period (``None`` unless a whole number
    k >= 1 of them, within :data:`PERIOD_TOLERANCE_S`)."""
    if not (math.isfinite(control_period_s) and math.isfinite(step_length_s) and step_length_s > 0):
        return None
    k = round(control_period_s / step_length_s)
    if k < 1 or abs(control_period_s - k * step_length_s) > PERIOD_TOLERANCE_S:
        return None
    return k


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario table. Raises :class:`ScenarioError`."""
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "must be a table")
    if "source" in data:
        raise ScenarioError(source, "source", "unknown key")
    try:
        sc = Scenario.model_validate({**data, "source": source})
    except ValidationError as err:
        raise _error_from_pydantic(source, err) from None
    _check_layout(source, sc)
    return sc


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with ecodrive."""
    folder = resources.files("ecodrive") / "scenarios"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name (e.g. ``"arlington"``) or a TOML file by path."""
    text: str
    path = Path(name_or_path)
    if path.suffix != ".toml" and str(name_or_path) in builtin_scenarios():
        res = resources.files("ecodrive") / "scenarios" / f"{name_or_path}.toml"
        source = f"<built-in {name_or_path}>"
        text = res.read_text(encoding="utf-8")
    else:
        source = str(name_or_path)
        if not path.is_file():
            known = ", ".join(builtin_scenarios())
            raise ScenarioError(
                source, "(file)", f"no such file and not a built-in scenario (built-in: {known})"
            )
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(source, "(file)", f"cannot read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "(toml)", f"not valid TOML: {exc}") from None
    if not data:
        raise ScenarioError(source, "(file)", "empty scenario: required keys name and [route] missing")
    return scenario_from_dict(data, source)
