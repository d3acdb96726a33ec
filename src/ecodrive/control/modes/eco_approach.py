"""Eco-Approach: when no pass in green is feasible, a smooth approach to the light that idles as little as
possible.

Two shapes, tried in order (paper, section 2: "decelerates smoothly and spends as little time as possible
while idling during the red light"):

1. *glide*: a jerk-limited slow-down to a cruise speed of at least ``min_glide_speed_mps`` that brings the
   front to the line just as a green window opens (plus the start margin), so the ego never stops;
2. *stop*: the gentlest jerk-limited stop (peak deceleration between ``min_stop_decel_mps2`` and the comfort
   limit) that ends ``stop_target_before_line_m`` before the line. Starting the deceleration now makes the
   stop as late as possible, so the idling at red is as short as possible; with fuel cut-off below zero wheel
   power the deceleration itself burns only the idle rate. If even the comfort limit cannot stop in time, the
   stop uses up to the braking limit (``ControllerParams.max_brake_decel_mps2``).

The plan is followed with a small feedback and planned again when the tracking error grows or the signal
changes state. A last guard brakes to the line whenever the next period would carry the front over it while
the light is not green: the mode never enters on red and never stops beyond the line.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from ecodrive.control.modes.profiles import JerkProfile, settle_speed_mps, stop_at
from ecodrive.control.modes.tracking import PlanTracker, TrackingParams
from ecodrive.control.modes.v2i_common import (
    SpeedLimitMap,
    Window,
    accel_limit_mps2,
    bisect_decreasing,
    cruise_profile,
    green_windows,
    lowest_limit_mps,
)
from ecodrive.control.stopping import stopped_at_line
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    ModeContext,
    Observation,
    SignalState,
)
from ecodrive.vehicle.params import VehicleParams


@dataclass(frozen=True)
class EcoApproachParams:
    """Shapes, margins and the final guard of Eco-Approach."""

    min_glide_speed_mps: float = 2.0
    """Lowest cruise speed of a glide: the creep speed of an automatic in drive at idle (~1.5-2.5 m/s); a
    slower glide is a stop in all but name [m/s]."""
    min_stop_decel_mps2: float = 0.5
    """Smallest peak deceleration of a planned stop; a gentler stop would crawl for a long way, so the speed
    is held and the stop at this deceleration comes later [m/s^2]."""
    stop_target_before_line_m: float = 0.25
    """The front aims to stop this far before the line: the middle of the 0.5 m tolerance [m]."""
    stopped_zone_m: float = 1.0
    """Standing still within this distance of the line counts as stopped at the line [m]."""
    green_start_margin_s: float = 1.0
    """A glide reaches the line at least this long after the green starts (as Pass-at-Green) [s]."""
    green_end_margin_s: float = 2.0
    """A glide reaches the line at least this long before the green ends (as Pass-at-Green) [s]."""
    max_windows: int = 3
    """Green windows considered for a glide."""
    assumed_green_s: float = 10.0
    """Green duration assumed without a broadcast program (as Pass-at-Green) [s]."""
    emergency_jerk_mps3: float = 10.0
    """Jerk allowed when the comfort limits cannot stop before the line (an emergency, not a planned
    manoeuvre) [m/s^3]."""
    line_guard_m: float = 0.05
    """The final guard stops the front at least this far before the line [m]."""
    tracking: TrackingParams = field(default_factory=TrackingParams)
    """Following of the plan and re-planning thresholds."""


@dataclass(frozen=True)
class ApproachPlan:
    """The approach being followed."""

    kind: Literal["glide", "stop"]
    """Glide through the next green, or stop at the line."""
    profile: JerkProfile
    """Planned profile from now (t = 0, s = 0)."""
    arrival_time_s: float
    """Absolute time the front reaches the line (glide) or the ego comes to rest (stop) [s]."""
    window: Window | None
    """The green window of a glide."""
    emergency: bool = False
    """Whether the stop needs more than the comfort limits."""


def plan_glide(
    distance_m: float,
    t_s: float,
    speed_mps: float,
    accel_mps2: float,
    speed_limit_mps: float,
    windows: Sequence[Window],
    params: ControllerParams,
    ap: EcoApproachParams,
    accel_max_mps2: float,
) -> ApproachPlan | None:
    """A glide that reaches the line as the first reachable green window opens (plus the margin) without going
    below ``min_glide_speed_mps`` nor above the current speed (speeding up is Pass-at-Green's business);
    ``None`` if the ego would have to stop first."""
    v_keep = settle_speed_mps(speed_mps, accel_mps2, params.jerk_limit_mps3)
    v_min = ap.min_glide_speed_mps
    v_max = max(min(speed_limit_mps, v_keep), v_min)

    def arrival(v_c: float) -> float:
        return cruise_profile(speed_mps, accel_mps2, v_c, params, accel_max_mps2).time_at_distance(distance_m)

    t_slow, t_fast = arrival(v_min), arrival(v_max)
    for w in windows:
        lo_t = w[0] + ap.green_start_margin_s - t_s
        hi_t = w[1] - ap.green_end_margin_s - t_s
        if hi_t < max(lo_t, 0.0):
            continue
        if t_slow < lo_t:
            return None  # even the slowest glide is early: the ego has to stop and wait for this green
        if t_fast > hi_t:
            continue  # this green is over before the ego can get there
        v_c = v_max if t_fast >= lo_t else bisect_decreasing(arrival, lo_t, v_min, v_max)[0]
        prof = cruise_profile(speed_mps, accel_mps2, v_c, params, accel_max_mps2)
        return ApproachPlan("glide", prof, t_s + prof.time_at_distance(distance_m), w)
    return None


def stop_target_m(distance_m: float, target_before_line_m: float, guard_m: float) -> float:
    """Distance to cover for a stop ``target_before_line_m`` before the line, or just short of the line
    (``guard_m``) when the ego is already past that point [m]."""
    target = distance_m - target_before_line_m
    return target if target > guard_m else max(distance_m - guard_m, 0.0)


def gentlest_stop(
    distance_m: float,
    speed_mps: float,
    accel_mps2: float,
    params: ControllerParams,
    *,
    decel_min_mps2: float,
    target_before_line_m: float,
    guard_m: float,
    creep_mps: float,
    accel_max_mps2: float,
    emergency_jerk_mps3: float,
) -> tuple[JerkProfile, bool] | None:
    """(profile, emergency) of the gentlest jerk-limited stop before the line (see :func:`stop_target_m`): peak
    deceleration from ``decel_min_mps2`` to the comfort limit, or, if that cannot stop in time, up to the
    braking limit with the emergency jerk (``emergency`` true); ``None`` if even that cannot stop before the
    line."""
    target = stop_target_m(distance_m, target_before_line_m, guard_m)
    prof = stop_at(
        speed_mps,
        accel_mps2,
        target,
        min(decel_min_mps2, params.comfort_decel_mps2),
        params.comfort_decel_mps2,
        params.jerk_limit_mps3,
        creep_mps=creep_mps,
        accel_max_mps2=accel_max_mps2,
    )
    if prof is not None:
        return prof, False
    for d_stop in (target, max(distance_m - guard_m, 0.0)):
        hard = stop_at(
            speed_mps,
            accel_mps2,
            d_stop,
            params.comfort_decel_mps2,
            params.max_brake_decel_mps2,
            emergency_jerk_mps3,
        )
        if hard is not None:
            return hard, True
    return None


def plan_stop(
    distance_m: float,
    t_s: float,
    speed_mps: float,
    accel_mps2: float,
    params: ControllerParams,
    ap: EcoApproachParams,
    accel_max_mps2: float,
) -> ApproachPlan | None:
    """The gentlest jerk-limited stop ``stop_target_before_line_m`` before the line (the braking limit and the
    emergency jerk if the comfort limits do not suffice); ``None`` if the ego cannot stop before the line."""
    found = gentlest_stop(
        distance_m,
        speed_mps,
        accel_mps2,
        params,
        decel_min_mps2=ap.min_stop_decel_mps2,
        target_before_line_m=ap.stop_target_before_line_m,
        guard_m=ap.line_guard_m,
        creep_mps=ap.min_glide_speed_mps,
        accel_max_mps2=accel_max_mps2,
        emergency_jerk_mps3=ap.emergency_jerk_mps3,
    )
    if found is None:
        return None
    prof, emergency = found
    return ApproachPlan("stop", prof, t_s + prof.duration_s, None, emergency)


def line_guard_accel_mps2(
    speed_mps: float, accel_mps2: float, distance_m: float, dt_s: float, guard_m: float, max_decel_mps2: float
) -> float:
    """``accel_mps2``, or the braking that stops the front ``guard_m`` before the line if ``accel_mps2`` would
    carry it to within ``guard_m`` of the line in the next period [m/s^2]."""
    v = max(speed_mps, 0.0)
    room = distance_m - guard_m
    travel = v * dt_s + 0.5 * accel_mps2 * dt_s * dt_s
    if accel_mps2 < 0.0 and v + accel_mps2 * dt_s < 0.0:
        travel = v * v / (-2.0 * accel_mps2)  # comes to rest within the period
    if travel < room:
        return accel_mps2
    a_req = -v / dt_s if room <= 1e-3 else -(v * v) / (2.0 * room)
    return max(min(a_req, accel_mps2), -max_decel_mps2)


def standstill_accel_mps2(speed_mps: float, dt_s: float, decel_mps2: float) -> float:
    """Deceleration that brings a crawling ego to rest within one period and holds it there (0 at rest)
    [m/s^2]."""
    return -min(max(speed_mps, 0.0) / dt_s, decel_mps2)


class EcoApproach:
    """The Eco-Approach mode for the nearest signal in SPaT range: glide to the next green, or stop at the
    line."""

    name = "eco-approach"

    def __init__(
        self,
        params: ControllerParams,
        vehicle: VehicleParams,
        approach: EcoApproachParams | None = None,
        limits: SpeedLimitMap | None = None,
    ) -> None:
        self.params = params
        self.vehicle = vehicle
        self.ap = approach or EcoApproachParams()
        self.limits = limits
        """Speed limits ahead from the map; without it, the limit at the ego holds up to the line."""
        self.reset()

    def reset(self) -> None:
        """Forget the plan, the signal and the plan count."""
        self._forget(None)
        self.plans_made = 0
        """Plans made since the last reset (a measure of re-planning)."""

    def _forget(self, signal_id: str | None) -> None:
        self._signal_id = signal_id
        self._plan: ApproachPlan | None = None
        self._tracker: PlanTracker | None = None
        self._state: SignalState | None = None
        self._d0_m = 0.0

    @property
    def plan(self) -> ApproachPlan | None:
        """The approach being followed, if any."""
        return self._plan

    def stopped_at_line(self, obs: Observation) -> bool:
        """Whether the ego stands still at the line of the nearest signal."""
        msg = obs.spat[0] if obs.spat else None
        return msg is not None and stopped_at_line(
            obs.speed_mps, msg.distance_m, self.params.stop_speed_mps, self.ap.stopped_zone_m
        )

    def _glide(self, obs: Observation, distance_m: float, windows: list[Window]) -> ApproachPlan | None:
        a_up = accel_limit_mps2(self.params, self.vehicle, obs.speed_limit_mps, obs.grade_rad)
        return plan_glide(
            distance_m,
            obs.t_s,
            obs.speed_mps,
            obs.accel_mps2,
            lowest_limit_mps(obs, distance_m, self.limits),
            windows,
            self.params,
            self.ap,
            a_up,
        )

    def _start(self, obs: Observation, distance_m: float, plan: ApproachPlan | None) -> None:
        self._plan = plan
        self._d0_m = distance_m
        self._tracker = None
        if plan is not None:
            self._tracker = PlanTracker(plan.profile, obs.t_s, 0.0)
            self.plans_made += 1

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Follow the approach plan, planning it when needed; hold the ego at the line once stopped.

        A new plan is made when the ego is off its plan; when the signal changes state, a glide is planned again
        (its timing may have moved), while a stop on track is kept unless a glide has become possible.
        """
        msg = obs.spat[0] if obs.spat else None
        if msg is None or msg.distance_m <= 0.0:
            self._forget(None)
            return Decision(
                accel_mps2=0.0, speed_mps=obs.speed_mps, applies=False, reason="no signal ahead in SPaT range"
            )
        if msg.signal_id != self._signal_id:
            self._forget(msg.signal_id)
        dt = self.params.control_period_s
        d = msg.distance_m
        if self.stopped_at_line(obs):
            self._plan = self._tracker = None
            a = standstill_accel_mps2(obs.speed_mps, dt, self.params.comfort_decel_mps2)
            reason = (
                "stopped at the line: green, ready to depart" if msg.state == "G" else "waiting for green"
            )
            return Decision(accel_mps2=a, speed_mps=0.0, finished=True, reason=reason)
        tr, plan = self._tracker, self._plan
        state_changed = msg.state != self._state
        self._state = msg.state
        on_track = tr is not None and tr.on_track(obs.t_s, self._d0_m - d, obs.speed_mps, self.ap.tracking)
        if not on_track or plan is None or (state_changed and plan.kind == "glide"):
            windows = green_windows(msg, obs.t_s, self.ap.max_windows, self.ap.assumed_green_s)
            new = self._glide(obs, d, windows)
            if new is None:
                a_up = accel_limit_mps2(self.params, self.vehicle, obs.speed_limit_mps, obs.grade_rad)
                new = plan_stop(d, obs.t_s, obs.speed_mps, obs.accel_mps2, self.params, self.ap, a_up)
            self._start(obs, d, new)
        elif state_changed:  # a stop on track: switch only to a glide the new timing allows
            windows = green_windows(msg, obs.t_s, self.ap.max_windows, self.ap.assumed_green_s)
            glide = self._glide(obs, d, windows)
            if glide is not None:
                self._start(obs, d, glide)
        if self._tracker is None or self._plan is None:
            v, a = 0.0, -self.params.max_brake_decel_mps2
            reason = "cannot stop before the line: full braking"
        else:
            v, a = self._tracker.command(obs.t_s, self._d0_m - d, obs.speed_mps, dt, self.ap.tracking)
            limit = (
                self.params.max_brake_decel_mps2 if self._plan.emergency else self.params.comfort_decel_mps2
            )
            a = min(max(a, -limit), self.params.comfort_accel_mps2)
            p = self._plan
            if p.kind == "glide":
                reason = (
                    f"glide at {p.profile.end_speed_mps:.1f} m/s to the green at t = {p.arrival_time_s:.1f} s"
                )
            else:
                reason = "stop at the line" + (" (hard braking)" if p.emergency else "")
        if msg.state != "G":
            a = line_guard_accel_mps2(
                obs.speed_mps, a, d, dt, self.ap.line_guard_m, self.params.max_brake_decel_mps2
            )
        return Decision(accel_mps2=a, speed_mps=v, reason=reason)
