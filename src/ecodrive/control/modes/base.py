"""The interface every driving mode implements, and the controller parameters they share."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from ecodrive.control.types import Observation


@dataclass(frozen=True)
class ControllerParams:
    """Parameters shared by the modes and the high-level controller (units in the names)."""

    control_period_s: float = 0.1
    """Period at which the controller runs [s]."""
    comfort_accel_mps2: float = 1.5
    """Comfort acceleration limit for planned manoeuvres [m/s^2]."""
    comfort_decel_mps2: float = 2.0
    """Comfort deceleration limit for planned manoeuvres (positive number) [m/s^2]."""
    jerk_limit_mps3: float = 2.0
    """Comfort jerk limit of planned profiles [m/s^3]."""
    spat_range_m: float = 300.0
    """V2I communication range: SPaT is received from signals closer than this [m]."""
    sensor_range_m: float = 150.0
    """Perception range for the lead vehicle [m]."""
    v2v_range_m: float = 300.0
    """V2V communication range [m]."""
    stop_sign_wait_s: float = 5.0
    """Wait at a STOP sign after the full stop (the paper's 5 s) [s]."""
    stop_speed_mps: float = 0.1
    """Below this speed the ego counts as stopped [m/s]."""
    max_brake_decel_mps2: float = 8.0
    """Emergency braking capability (the vehicle's limit) [m/s^2]."""
    time_weight_g_per_s: float = 1.5
    """Time weight of the modes that price time, as the DP's (``ecodrive.optimize.DEFAULT_TIME_WEIGHT_G_PER_S``) [g/s]."""


@dataclass(frozen=True)
class Recommendation:
    """One mode's output at one step."""

    speed_mps: float
    """Recommended speed [m/s]."""
    accel_mps2: float
    """Acceleration that tracks the recommendation over the next period [m/s^2]."""
    active: bool = True
    """Whether the mode applies now (e.g. PaG only with a signal in range)."""
    reason: str = ""
    """Short human-readable reason (logged on mode changes)."""


class SpeedReference(Protocol):
    """A distance-indexed reference speed, e.g. the Eco-Cruise DP profile."""

    def speed_at(self, s_m: float) -> float:
        """Reference speed at a position [m/s]."""
        ...

    def accel_at(self, s_m: float) -> float:
        """Reference acceleration at a position [m/s^2]."""
        ...


class Mode(Protocol):
    """A driving mode: constructed with its parameters, reset at the start of a run, updated every step."""

    name: str

    def reset(self) -> None:
        """Forget any state (plans, filters) from a previous run."""
        ...

    def update(self, obs: Observation) -> Recommendation:
        """The mode's recommendation for this step."""
        ...
