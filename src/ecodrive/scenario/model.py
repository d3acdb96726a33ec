"""The scenario's schema: the validated, frozen objects a scenario file becomes (keys in ``docs/scenarios.md``)."""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ecodrive.defaults import (
    COMFORT_ACCEL_MPS2,
    COMFORT_DECEL_MPS2,
    DEFAULT_SEED,
    DEFAULT_TIME_WEIGHT_G_PER_S,
    JERK_LIMIT_MPS3,
)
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
