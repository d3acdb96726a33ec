"""Eco-Stop: a smooth, fuel-economic full stop at a STOP sign known from the map, the wait, then readiness to
depart.

The paper (section 2) has the ego stop at the sign, wait 5 s and then depart with Eco-Departure. The approach
is chosen among jerk-limited stops that end at rest ``stop_target_before_line_m`` before the line: keep the
current speed, then brake with a peak deceleration from ``min_stop_decel_mps2`` to the comfort limit (several
candidates), or the gentlest stop that starts braking now. Each is priced with the fuel model plus the time
weight over the same distance and the cheapest is followed (with the paper's fuel model and fuel cut-off, a
stop that brakes now costs the idle rate for longer, a later, firmer one drives longer at cruise power: which
is cheaper depends on the speed and the time weight, so the choice is computed, not assumed).

States: approach -> stopped (the wait of ``ControllerParams.stop_sign_wait_s`` runs from the moment the ego
stands still at the line) -> ready (:attr:`EcoStop.ready_to_depart`; the mode reports itself inactive so the
controller hands over to Eco-Departure; with traffic the simulator's right-of-way decides when, see
``Observation.junction_clear``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ecodrive.control.modes.eco_approach import (
    gentlest_stop,
    line_guard_accel_mps2,
    standstill_accel_mps2,
    stop_target_m,
)
from ecodrive.control.modes.profiles import JerkProfile, cruise_then_stop, settle_speed_mps, stop_distance_m
from ecodrive.control.modes.tracking import PlanTracker, TrackingParams, profile_cost_g
from ecodrive.control.modes.v2i_common import SpeedLimitMap, accel_limit_mps2, lowest_limit_mps
from ecodrive.control.stopping import STOP_TARGET_BEFORE_LINE_M, stop_accel_mps2
from ecodrive.control.types import NO_CONTEXT, ControllerParams, Decision, ModeContext, Observation
from ecodrive.defaults import DEFAULT_TIME_WEIGHT_G_PER_S
from ecodrive.vehicle.fuel import DEFAULT_FUEL_MODEL, FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams

CREEP_MAX_SPEED_MPS = 2.0
"""Top speed of the creep up to a STOP line after stopping short of it behind a queue (walking pace) [m/s]."""
CREEP_ACCEL_MPS2 = 0.8
"""Acceleration of that creep: about half the comfort acceleration, for a manoeuvre of a few metres [m/s^2]."""
CREEP_SETTLE_S = 0.5
"""The creep reaches its target speed within this time (proportional speed control) [s]."""
CREEP_DECEL_MPS2 = 0.5
"""The creep's target speed is the one that stops on the line at this deceleration [m/s^2]."""
CREEP_STOP_LAW_M = 3.0
"""Within this distance of the line the terminal stop law caps the creep [m]."""


def creep_accel_mps2(speed_mps: float, distance_to_line_m: float, params: ControllerParams) -> float:
    """Acceleration that creeps up to a stop line at walking pace and stops on it [m/s^2]: the V2I room's
    answer when the ego is slow short of the STOP line (behind a queue that has since moved on)."""
    room = max(distance_to_line_m - STOP_TARGET_BEFORE_LINE_M, 0.0)
    v_target = min(CREEP_MAX_SPEED_MPS, (2.0 * CREEP_DECEL_MPS2 * room) ** 0.5)
    a = (v_target - speed_mps) / CREEP_SETTLE_S
    a = min(max(a, -params.comfort_decel_mps2), CREEP_ACCEL_MPS2)
    if distance_to_line_m < CREEP_STOP_LAW_M:
        return min(a, stop_accel_mps2(speed_mps, distance_to_line_m))
    return a


@dataclass(frozen=True)
class EcoStopParams:
    """Candidates, cost and activation of Eco-Stop."""

    stop_target_before_line_m: float = 0.25
    """The front aims to stop this far before the line: the middle of the 0.5 m tolerance [m]."""
    stopped_zone_m: float = 1.0
    """Standing still within this distance of the line counts as the full stop at the sign [m]."""
    min_stop_decel_mps2: float = 0.5
    """Gentlest peak deceleration among the candidates [m/s^2]."""
    n_candidates: int = 7
    """Peak decelerations evaluated, evenly spaced from ``min_stop_decel_mps2`` to the comfort limit."""
    time_weight_g_per_s: float = DEFAULT_TIME_WEIGHT_G_PER_S
    """Price of time in the cost: the Eco-Cruise DP's default, so the modes and the DP trade fuel against time
    alike (pass the scenario's value when it differs) [g/s]."""
    activation_margin_m: float = 10.0
    """Eco-Stop takes over this far before the distance of the gentlest candidate stop from the current speed
    [m]."""
    creep_speed_mps: float = 2.0
    """From near rest short of the line, the ego creeps up at this speed [m/s]."""
    emergency_jerk_mps3: float = 10.0
    """Jerk allowed when the comfort limits cannot stop before the line [m/s^3]."""
    line_guard_m: float = 0.05
    """The final guard stops the front at least this far before the line [m]."""
    cost_dt_s: float = 0.1
    """Time step of the fuel integration in the candidate cost [s]."""
    tracking: TrackingParams = field(default_factory=TrackingParams)
    """Following of the plan and re-planning thresholds."""


@dataclass(frozen=True)
class StopCandidate:
    """One evaluated stop profile."""

    peak_decel_mps2: float
    """Peak deceleration of the braking [m/s^2]."""
    profile: JerkProfile
    """Profile from now (t = 0, s = 0) to rest at the stop target."""
    fuel_g: float
    """Fuel until rest [g]."""
    cost_g: float
    """Fuel plus the time weight times the duration [g]."""
    emergency: bool = False
    """Whether the stop needs more than the comfort limits."""


def stop_candidates(
    distance_m: float,
    speed_mps: float,
    accel_mps2: float,
    params: ControllerParams,
    sp: EcoStopParams,
    fuel_model: FuelModel,
    *,
    accel_max_mps2: float | None = None,
    grade_rad: float = 0.0,
    speed_cap_mps: float = math.inf,
) -> list[StopCandidate]:
    """Every feasible candidate stop ending ``stop_target_before_line_m`` before the line, priced.

    If none fits within the comfort limits, the single candidate is the stop with up to the braking limit and
    the emergency jerk; an empty list means the ego cannot stop before the line. Above ``speed_cap_mps`` (the
    lowest limit before the line), the candidates first slow down to it, and the stop braking from the
    current speed is left out.
    """
    j = params.jerk_limit_mps3
    a_up = params.comfort_accel_mps2 if accel_max_mps2 is None else accel_max_mps2
    d_min = min(sp.min_stop_decel_mps2, params.comfort_decel_mps2)
    found = gentlest_stop(
        distance_m,
        speed_mps,
        accel_mps2,
        params,
        decel_min_mps2=d_min,
        target_before_line_m=sp.stop_target_before_line_m,
        guard_m=sp.line_guard_m,
        creep_mps=sp.creep_speed_mps,
        accel_max_mps2=a_up,
        emergency_jerk_mps3=sp.emergency_jerk_mps3,
    )
    if found is None:
        return []
    gentlest, emergency = found
    profiles: list[tuple[float, JerkProfile, bool]] = [(-gentlest.accel_range_mps2[0], gentlest, emergency)]
    cruise = min(settle_speed_mps(speed_mps, accel_mps2, j), speed_cap_mps)
    if not emergency and cruise >= sp.creep_speed_mps:
        target = stop_target_m(distance_m, sp.stop_target_before_line_m, sp.line_guard_m)
        for d_p in np.linspace(d_min, params.comfort_decel_mps2, max(sp.n_candidates, 2)):
            prof = cruise_then_stop(
                speed_mps, accel_mps2, cruise, target, float(d_p), a_up, params.comfort_decel_mps2, j
            )
            if prof is not None:
                profiles.append((float(d_p), prof, False))
        if len(profiles) > 1 and speed_mps > speed_cap_mps + 1e-6:
            profiles.pop(0)  # braking from above the cap would cross the lower zone too fast
    out = []
    for d_p, prof, emergency in profiles:
        fuel, cost = profile_cost_g(
            prof, fuel_model, prof.duration_s, sp.time_weight_g_per_s, grade_rad, sp.cost_dt_s
        )
        out.append(StopCandidate(d_p, prof, fuel, cost, emergency))
    return out


def plan_stop_sign(
    distance_m: float,
    speed_mps: float,
    accel_mps2: float,
    params: ControllerParams,
    sp: EcoStopParams,
    fuel_model: FuelModel,
    *,
    accel_max_mps2: float | None = None,
    grade_rad: float = 0.0,
    speed_cap_mps: float = math.inf,
) -> StopCandidate | None:
    """The cheapest candidate stop (fuel plus time weight), or ``None`` if the ego cannot stop before the
    line."""
    cands = stop_candidates(
        distance_m,
        speed_mps,
        accel_mps2,
        params,
        sp,
        fuel_model,
        accel_max_mps2=accel_max_mps2,
        grade_rad=grade_rad,
        speed_cap_mps=speed_cap_mps,
    )
    return min(cands, key=lambda c: c.cost_g) if cands else None


class EcoStop:
    """The Eco-Stop mode for the next STOP sign from the map (``Observation.next_stop_sign``)."""

    name = "eco-stop"

    def __init__(
        self,
        params: ControllerParams,
        vehicle: VehicleParams,
        stop: EcoStopParams | None = None,
        fuel_model: FuelModel | None = None,
        limits: SpeedLimitMap | None = None,
    ) -> None:
        self.params = params
        self.vehicle = vehicle
        self.sp = stop or EcoStopParams()
        self.fuel_model = fuel_model or get_fuel_model(DEFAULT_FUEL_MODEL, vehicle)
        self.limits = limits
        """Speed limits ahead from the map; without it, the limit at the ego holds up to the line."""
        self.reset()

    def reset(self) -> None:
        """Forget the sign, the plan, the wait and the plan count."""
        self._forget(None)
        self.plans_made = 0
        """Plans made since the last reset (a measure of re-planning)."""

    def _forget(self, sign_id: str | None) -> None:
        self._sign_id = sign_id
        self._plan: StopCandidate | None = None
        self._tracker: PlanTracker | None = None
        self._d0_m = 0.0
        self._stopped_since_s: float | None = None
        self._ready = False

    @property
    def plan(self) -> StopCandidate | None:
        """The stop being followed, if any."""
        return self._plan

    @property
    def stopped_since_s(self) -> float | None:
        """When the full stop at the line began [s]."""
        return self._stopped_since_s

    @property
    def ready_to_depart(self) -> bool:
        """Whether the ego has stopped at the sign and waited ``stop_sign_wait_s``."""
        return self._ready

    def activation_distance_m(self, speed_mps: float, accel_mps2: float = 0.0) -> float:
        """Distance to the sign below which Eco-Stop takes over [m]."""
        d = stop_distance_m(speed_mps, accel_mps2, self.sp.min_stop_decel_mps2, self.params.jerk_limit_mps3)
        return d + self.sp.activation_margin_m

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Approach, stop, wait; inactive (and :attr:`ready_to_depart`) once the wait is over."""
        sign = obs.next_stop_sign
        if sign is None or sign.distance_m < -self.sp.stopped_zone_m:
            self._forget(None)
            return Decision(
                accel_mps2=0.0, speed_mps=obs.speed_mps, applies=False, reason="no STOP sign ahead"
            )
        if sign.id != self._sign_id:
            self._forget(sign.id)
        dt = self.params.control_period_s
        d = sign.distance_m
        if self._ready:
            why = "" if obs.junction_clear else " (junction not clear yet)"
            return Decision(
                accel_mps2=0.0,
                speed_mps=0.0,
                applies=False,
                finished=True,
                reason=f"waited at STOP sign {sign.id}: ready to depart{why}",
            )
        at_line = obs.speed_mps < self.params.stop_speed_mps and d <= self.sp.stopped_zone_m
        if self._stopped_since_s is None and at_line:
            self._stopped_since_s = obs.t_s
            self._plan = self._tracker = None
        if self._stopped_since_s is not None:
            waited = obs.t_s - self._stopped_since_s
            if waited + 1e-9 >= self.params.stop_sign_wait_s:
                self._ready = True
                return Decision(
                    accel_mps2=0.0,
                    speed_mps=0.0,
                    applies=False,
                    finished=True,
                    reason=f"waited {waited:.1f} s: ready to depart",
                )
            a = standstill_accel_mps2(obs.speed_mps, dt, self.params.comfort_decel_mps2)
            return Decision(
                accel_mps2=a,
                speed_mps=0.0,
                reason=f"stopped at STOP sign {sign.id}, waited {waited:.1f} s",
            )
        if self._tracker is None and d > self.activation_distance_m(obs.speed_mps, obs.accel_mps2):
            return Decision(
                accel_mps2=0.0,
                speed_mps=obs.speed_mps,
                applies=False,
                reason="STOP sign beyond the activation distance",
            )
        tr = self._tracker
        if tr is not None and not tr.on_track(obs.t_s, self._d0_m - d, obs.speed_mps, self.sp.tracking):
            self._tracker = None
        if self._tracker is None:
            a_up = accel_limit_mps2(self.params, self.vehicle, obs.speed_limit_mps, obs.grade_rad)
            self._plan = plan_stop_sign(
                d,
                obs.speed_mps,
                obs.accel_mps2,
                self.params,
                self.sp,
                self.fuel_model,
                accel_max_mps2=a_up,
                grade_rad=obs.grade_rad,
                speed_cap_mps=lowest_limit_mps(obs, d, self.limits),
            )
            self._d0_m = d
            if self._plan is not None:
                self._tracker = PlanTracker(self._plan.profile, obs.t_s, 0.0)
                self.plans_made += 1
        if self._tracker is None or self._plan is None:
            v, a, reason = (
                0.0,
                -self.params.max_brake_decel_mps2,
                "cannot stop before the STOP line: full braking",
            )
        else:
            v, a = self._tracker.command(obs.t_s, self._d0_m - d, obs.speed_mps, dt, self.sp.tracking)
            limit = (
                self.params.max_brake_decel_mps2 if self._plan.emergency else self.params.comfort_decel_mps2
            )
            a = min(max(a, -limit), self.params.comfort_accel_mps2)
            reason = f"stopping at STOP sign {sign.id} (peak {self._plan.peak_decel_mps2:.2f} m/s^2)"
        a = line_guard_accel_mps2(
            obs.speed_mps, a, d, dt, self.sp.line_guard_m, self.params.max_brake_decel_mps2
        )
        return Decision(accel_mps2=a, speed_mps=v, reason=reason)
