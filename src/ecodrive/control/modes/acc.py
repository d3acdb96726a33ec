"""Adaptive Cruise Control (ACC): car following from the ego's own sensors (gap and relative speed), no V2V.

Constant-time-gap spacing policy: the desired gap is ``d0 + h v`` and the control law is linear in the gap
error ``e = gap - (d0 + h v)`` and the relative speed ``v_lead - v`` (Milanes & Shladover 2014, "Modeling
cooperative and autonomous adaptive cruise control dynamic responses using experimental data", Transp. Res. C
48)::

    a_follow = k_gap e + k_speed (v_lead - v)        (k_speed_closing when e < 0 and v_lead < v)
    a_cruise = k_cruise (v_set - v)
    a        = clip(min(a_follow, a_cruise), -comfort_decel, comfort_accel)

``v_set`` is the Eco-Cruise reference when one is given, else the speed limit. The comfort clamp is the mode's
business only: emergencies are the safety layer's (:mod:`ecodrive.control.safety`), which may brake harder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    LeadVehicle,
    ModeContext,
    Observation,
    SpeedReference,
)
from ecodrive.vehicle.params import VehicleParams


@dataclass(frozen=True)
class AccParams:
    """Constant-time-gap ACC (gains of Milanes & Shladover 2014 for gap regulation)."""

    time_gap_s: float = 1.5
    """Time gap h: production ACCs offer settings of about 1.1-2.2 s (those of the PATH field tests,
    Nowakowski et al. 2010); 1.5 s is a middle setting [s]."""
    standstill_gap_m: float = 4.0
    """Gap d0 kept at standstill, added to h v: 3-5 m is usual for ACC stop-and-go [m]."""
    gap_gain_per_s2: float = 0.23
    """k_gap on the gap error: 0.23 s^-2, identified on a production ACC by Milanes & Shladover (2014)
    [1/s^2]."""
    speed_gain_per_s: float = 0.07
    """k_speed on the relative speed: 0.07 s^-1 (Milanes & Shladover 2014) [1/s]."""
    closing_speed_gain_per_s: float = 0.5
    """k_speed while closer than desired and closing: the light 0.07 s^-1 leaves the response underdamped
    (zeta ~0.4 at h = 1.5 s) and late when the lead brakes, so the law switches to a firmer gain, as Xiao,
    Wang & van Arem (2017, TRR 2623) do with their separate collision-avoidance regime; 0.5 s^-1 makes zeta
    ~0.9 [1/s]."""
    cruise_gain_per_s: float = 0.4
    """k_cruise of the speed-control regime (no lead, or a lead far ahead): 0.4 s^-1 as in Xiao et al. (2017)
    and SUMO's ACC model [1/s]."""

    def __post_init__(self) -> None:
        for name in ("time_gap_s", "gap_gain_per_s2", "cruise_gain_per_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("standstill_gap_m", "speed_gain_per_s", "closing_speed_gain_per_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


def desired_gap_m(speed_mps: float, time_gap_s: float, standstill_gap_m: float) -> float:
    """Constant-time-gap spacing policy d0 + h v [m]."""
    return standstill_gap_m + time_gap_s * max(0.0, speed_mps)


def set_speed_mps(obs: Observation, reference: SpeedReference | None) -> float:
    """Cruise set speed: the Eco-Cruise reference at the ego's position (never above the limit), else the
    limit."""
    if reference is None:
        return obs.speed_limit_mps
    return min(reference.speed_at(obs.s_m), obs.speed_limit_mps)


def cruise_accel_mps2(speed_mps: float, set_speed_mps: float, gain_per_s: float) -> float:
    """Speed-control regime: a proportional law towards the set speed [m/s^2]."""
    return gain_per_s * (set_speed_mps - speed_mps)


def follow_accel_mps2(
    gap_error_m: float,
    relative_speed_mps: float,
    gap_gain_per_s2: float,
    speed_gain_per_s: float,
    closing_speed_gain_per_s: float,
) -> float:
    """Gap-regulation law k_gap e + k_speed dv, with the closing gain when e < 0 and dv < 0 [m/s^2]."""
    k_speed = (
        closing_speed_gain_per_s if (gap_error_m < 0.0 and relative_speed_mps < 0.0) else speed_gain_per_s
    )
    return gap_gain_per_s2 * gap_error_m + k_speed * relative_speed_mps


def clamp_comfort(accel_mps2: float, controller: ControllerParams) -> float:
    """Clip to the comfort limits [-comfort_decel, comfort_accel] [m/s^2]."""
    return min(controller.comfort_accel_mps2, max(-controller.comfort_decel_mps2, accel_mps2))


def recommendation(
    obs: Observation, accel_mps2: float, controller: ControllerParams, active: bool, reason: str
) -> Decision:
    """A Decision whose speed is the one reached at the end of the next period [m/s]."""
    if not math.isfinite(accel_mps2):
        raise ValueError(f"non-finite acceleration {accel_mps2!r} at t = {obs.t_s:.2f} s")
    speed = max(0.0, obs.speed_mps + accel_mps2 * controller.control_period_s)
    return Decision(accel_mps2=accel_mps2, speed_mps=speed, applies=active, reason=reason)


class AccMode:
    """ACC car following (no V2V), with a speed-control regime towards the Eco-Cruise speed or the limit."""

    name = "acc"

    def __init__(
        self,
        controller: ControllerParams,
        vehicle: VehicleParams,
        params: AccParams | None = None,
        reference: SpeedReference | None = None,
    ) -> None:
        self.controller = controller
        self.vehicle = vehicle
        self.params = params if params is not None else AccParams()
        self.reference = reference

    def reset(self) -> None:
        """ACC keeps no state."""

    def desired_gap_m(self, speed_mps: float) -> float:
        """The gap this ACC regulates to at a speed [m]."""
        return desired_gap_m(speed_mps, self.params.time_gap_s, self.params.standstill_gap_m)

    def follow_accel_mps2(self, obs: Observation, lead: LeadVehicle) -> float:
        """Unclamped gap-regulation acceleration behind ``lead`` [m/s^2]."""
        p = self.params
        e = lead.gap_m - self.desired_gap_m(obs.speed_mps)
        return follow_accel_mps2(
            e,
            lead.speed_mps - obs.speed_mps,
            p.gap_gain_per_s2,
            p.speed_gain_per_s,
            p.closing_speed_gain_per_s,
        )

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """min(cruise, follow), clipped to the comfort limits; inactive without a lead."""
        v_set = set_speed_mps(obs, self.reference)
        a = cruise_accel_mps2(obs.speed_mps, v_set, self.params.cruise_gain_per_s)
        if obs.lead is None:
            return recommendation(obs, clamp_comfort(a, self.controller), self.controller, False, "no lead")
        a_follow = self.follow_accel_mps2(obs, obs.lead)
        reason = "following lead (ACC)" if a_follow < a else "lead far: cruise speed"
        return recommendation(
            obs, clamp_comfort(min(a, a_follow), self.controller), self.controller, True, reason
        )
