"""Pass-at-Green (PaG): pass the next traffic light in green by accelerating, keeping the speed, or
decelerating.

From the distance to the stop line, the SPaT message, the ego's speed and acceleration, the comfort limits and
the speed limit, PaG finds the cruise speeds ``v_c`` for which a jerk-limited speed change to ``v_c`` (then a
hold) brings the ego's front to the line inside a green window with margins, and picks one (paper, sections 2
and 3.2):

- the arrival time ``T(v_c)`` decreases with ``v_c``, so each green window gives an interval of speeds, found
  by bisection; the speeds lie between ``min_pass_speed_mps`` and the speed limit;
- if keeping the current speed arrives in green, PaG keeps it (the paper's "keeping its speed constant");
- otherwise it evaluates a few candidates per window with the fuel model and a time weight, over a common
  distance that includes the return to the reference speed after the line with the Transition State (eq.
  17-20), and takes the cheapest. A later, slower arrival therefore wins only if it saves more fuel than the
  time it costs;
- on yellow it passes only if it cannot stop comfortably and its rear clears the line before the yellow ends,
  with a margin.

The chosen profile is followed with a small feedback; PaG plans again when the tracking error grows or the
SPaT timing moves the planned arrival out of the green, and reports itself inactive when no pass is feasible
(the controller then uses Eco-Approach).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from ecodrive.control.modes.profiles import (
    JerkProfile,
    PlanTracker,
    TrackingParams,
    profile_cost_g,
    settle_speed_mps,
    speed_change,
    stop_distance_m,
)
from ecodrive.control.modes.transition import transition_duration_s, transition_samples
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    ModeContext,
    Observation,
    SpatMessage,
    SpeedReference,
)
from ecodrive.optimize import DEFAULT_TIME_WEIGHT_G_PER_S
from ecodrive.vehicle.dynamics import accel_limits_mps2
from ecodrive.vehicle.fuel import DEFAULT_FUEL_MODEL, FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams

PassOption = Literal["accelerate", "keep", "decelerate"]


class SpeedLimitMap(Protocol):
    """The speed limits ahead from the map (electronic horizon); :class:`ecodrive.route.Route` is one."""

    def speed_limit_between_mps(self, s0_m: float, s1_m: float) -> float | np.ndarray:
        """Lowest speed limit over [s0, s1] (route positions) [m/s]."""
        ...


def lowest_limit_mps(obs: Observation, distance_m: float, limits: SpeedLimitMap | None) -> float:
    """The lowest speed limit between the ego and ``distance_m`` ahead: from the map when there is one, else the
    limit at the ego (all the observation tells) [m/s]."""
    v = obs.speed_limit_mps
    if limits is not None and distance_m > 0.0:
        v = min(v, float(limits.speed_limit_between_mps(obs.s_m, obs.s_m + distance_m)))
    return v


Window = tuple[float, float]
"""A green interval (start, end) in absolute time [s]."""


@dataclass(frozen=True)
class PassAtGreenParams:
    """Margins, candidate set and cost of Pass-at-Green."""

    green_start_margin_s: float = 1.0
    """A planned arrival is at least this long after the green starts: covers SPaT timing jitter and the
    tracking error, and never asks the ego to be at the line at the very instant red ends [s]."""
    green_end_margin_s: float = 2.0
    """A planned arrival is at least this long before the green ends, so the ego crosses well before the
    yellow (half the 4 s yellow of a 35-45 mph approach, ITE practice) [s]."""
    keep_margin_s: float = 0.5
    """A running plan is kept while its arrival stays this far inside the green (or clears the yellow): the
    gap to the planning margins is the hysteresis that avoids re-planning at every small change [s]."""
    yellow_clear_margin_s: float = 1.0
    """On yellow the ego passes only if its rear crosses the line at least this long before the yellow ends
    [s]."""
    min_pass_speed_mps: float = 5.0
    """Lowest cruise speed PaG plans to pass with (~11 mph); slower arrivals are Eco-Approach's glide
    [m/s]."""
    time_weight_g_per_s: float = DEFAULT_TIME_WEIGHT_G_PER_S
    """Price of time in the cost: the Eco-Cruise DP's default, so the modes and the DP trade fuel against time
    alike (pass the scenario's value when it differs) [g/s]."""
    candidates_per_window: int = 7
    """Cruise speeds evaluated per feasible green window (evenly spaced over its speed interval)."""
    max_windows: int = 3
    """Green windows considered (the current or next one and the following ones)."""
    assumed_green_s: float = 10.0
    """Without a broadcast program, the green after the current red is assumed to last this long (a minimum
    green of urban actuated signals is 5-15 s) [s]."""
    recheck_period_s: float = 0.5
    """While no pass is feasible, PaG looks again at this period rather than at every step [s]."""
    cost_dt_s: float = 0.1
    """Time step of the fuel integration in the candidate cost [s]."""
    tracking: TrackingParams = field(default_factory=TrackingParams)
    """Following of the chosen profile and re-planning thresholds."""


@dataclass(frozen=True)
class PassCandidate:
    """One evaluated way of passing the light."""

    option: PassOption
    """Accelerate, keep the speed, or decelerate."""
    target_speed_mps: float
    """Cruise speed of the profile [m/s]."""
    arrival_time_s: float
    """Absolute time the front reaches the stop line [s]."""
    window: Window
    """The green window the arrival falls in (absolute times) [s]."""
    profile: JerkProfile
    """Planned profile from now (t = 0, s = 0), holding the cruise speed after the change."""
    fuel_g: float
    """Fuel over the common evaluation distance [g]."""
    cost_g: float
    """Fuel plus the time weight times the time over the common evaluation distance [g]."""


# ---- SPaT ----------------------------------------------------------------------------------------------
def green_windows(msg: SpatMessage, t_s: float, n_windows: int, assumed_green_s: float) -> list[Window]:
    """The next ``n_windows`` green intervals (start, end) of a SPaT message, in absolute time [s].

    With a broadcast fixed-time program the windows come from the program (the current green keeps its true
    start, possibly in the past). Without one: the current green (start unknown, ``-inf``) ends at
    ``min_end_time_s`` (the earliest it can end); after a red, green starts at ``likely_end_time_s`` (no
    earlier than ``min_end_time_s``) and is assumed to last ``assumed_green_s``; on yellow the next green is
    unknown.
    """
    prog = msg.program
    if prog is not None:
        k = math.floor((t_s - prog.offset_s) / prog.cycle_s)
        out: list[Window] = []
        while len(out) < n_windows:
            start = prog.offset_s + k * prog.cycle_s
            end = start + prog.green_s
            if end > t_s:
                out.append((start, end))
            k += 1
        return out
    if msg.state == "G":
        return [(-math.inf, msg.min_end_time_s)]  # started at an unknown time in the past
    if msg.state == "R":
        start = max(msg.likely_end_time_s, msg.min_end_time_s)
        return [(start, start + assumed_green_s)]
    return []


def yellow_end_s(msg: SpatMessage, window: Window) -> float | None:
    """Absolute end of the yellow that follows a green window [s]; ``None`` when it is not known."""
    if msg.program is not None:
        return window[1] + msg.program.yellow_s
    return None


def bisect_decreasing(
    fn: Callable[[float], float], target: float, lo: float, hi: float, iters: int = 40
) -> tuple[float, float]:
    """For ``fn`` non-increasing on [lo, hi] with ``fn(lo) >= target > fn(hi)``: the bracket ``(x_ge, x_lt)``
    around the crossing, ``fn(x_ge) >= target > fn(x_lt)``, narrowed by bisection."""
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if fn(mid) >= target:
            lo = mid
        else:
            hi = mid
    return lo, hi


# ---- planning ------------------------------------------------------------------------------------------
def accel_limit_mps2(
    params: ControllerParams, vehicle: VehicleParams, speed_mps: float, grade_rad: float
) -> float:
    """Planning acceleration limit: the comfort limit, or less where the powertrain cannot give it [m/s^2]."""
    a_max = float(accel_limits_mps2(vehicle, max(speed_mps, 0.1), grade_rad)[1])
    return max(min(params.comfort_accel_mps2, 0.9 * a_max), 0.1)


def cruise_profile(
    v0_mps: float, a0_mps2: float, cruise_mps: float, params: ControllerParams, accel_max_mps2: float
) -> JerkProfile:
    """The jerk-limited change to ``cruise_mps`` within the comfort limits, then the hold."""
    return speed_change(
        v0_mps, a0_mps2, cruise_mps, accel_max_mps2, params.comfort_decel_mps2, params.jerk_limit_mps3
    )


def _transition_cost(
    v_line: float, v_after: float, fuel_model: FuelModel, grade_rad: float, dt_s: float
) -> tuple[float, float, float]:
    """(fuel [g], duration [s], distance [m]) of the Transition State from ``v_line`` to ``v_after``."""
    duration = transition_duration_s(v_line, v_after)
    if duration <= 1e-9:
        return 0.0, 0.0, 0.0
    n = max(math.ceil(duration / dt_s), 1)
    edges = np.linspace(0.0, duration, n + 1)
    mid = (0.5 * (edges[:-1] + edges[1:])).tolist()  # plain floats: the same arithmetic, no numpy scalars
    speeds, accels = transition_samples(v_line, v_after, mid)
    v = np.array(speeds)
    a = np.array(accels)
    widths = np.diff(edges)
    fuel = float(np.sum(fuel_model.rate_g_s(v, a, grade_rad) * widths))
    return fuel, duration, float(np.sum(v * widths))


def pass_candidates(
    distance_m: float,
    t_s: float,
    speed_mps: float,
    accel_mps2: float,
    speed_limit_mps: float,
    windows: Sequence[Window],
    params: ControllerParams,
    pag: PassAtGreenParams,
    fuel_model: FuelModel,
    v_after_mps: float,
    *,
    accel_max_mps2: float | None = None,
    grade_rad: float = 0.0,
) -> list[PassCandidate]:
    """Every evaluated feasible pass: per window, evenly spaced cruise speeds over the window's speed interval
    (and the keep speed where it lies inside), each priced over the same distance past the line."""
    a_up = params.comfort_accel_mps2 if accel_max_mps2 is None else accel_max_mps2
    v_keep = max(settle_speed_mps(speed_mps, accel_mps2, params.jerk_limit_mps3), 0.0)
    v_min, v_max = pag.min_pass_speed_mps, speed_limit_mps
    if v_max < v_min or distance_m <= 0.0:
        return []

    def arrival(v_c: float) -> float:
        return cruise_profile(speed_mps, accel_mps2, v_c, params, a_up).time_at_distance(distance_m)

    t_fast, t_slow = arrival(v_max), arrival(v_min)
    chosen: list[tuple[float, Window]] = []
    for w in windows:
        lo_t = w[0] + pag.green_start_margin_s - t_s
        hi_t = w[1] - pag.green_end_margin_s - t_s
        if hi_t < max(lo_t, 0.0) or t_fast > hi_t or t_slow < lo_t:
            continue
        # fastest speed arriving no earlier than lo_t, slowest arriving no later than hi_t
        v_hi = v_max if t_fast >= lo_t else bisect_decreasing(arrival, lo_t, v_min, v_max)[0]
        v_lo = (
            v_min
            if t_slow <= hi_t
            else bisect_decreasing(arrival, math.nextafter(hi_t, math.inf), v_min, v_max)[1]
        )
        if v_lo > v_hi:
            continue
        speeds = list(np.linspace(v_lo, v_hi, max(pag.candidates_per_window, 2)))
        if v_lo <= v_keep <= v_hi:
            speeds.append(v_keep)
        chosen.extend((float(v), w) for v in speeds)
    if not chosen:
        return []

    evaluated = []
    for v_c, w in chosen:
        prof = cruise_profile(speed_mps, accel_mps2, v_c, params, a_up)
        t_line = prof.time_at_distance(distance_m)
        v_line = prof.speed_at(t_line)
        tr = _transition_cost(v_line, v_after_mps, fuel_model, grade_rad, pag.cost_dt_s)
        evaluated.append((v_c, w, prof, t_line, tr))
    horizon_m = max(tr[2] for *_, tr in evaluated) + 1.0  # common distance past the line
    hold_rate = float(fuel_model.rate_g_s(v_after_mps, 0.0, grade_rad))
    out = []
    for v_c, w, prof, t_line, (fuel_tr, t_tr, d_tr) in evaluated:
        fuel_line, _ = profile_cost_g(prof, fuel_model, t_line, 0.0, grade_rad, pag.cost_dt_s)
        t_hold = (horizon_m - d_tr) / max(v_after_mps, 0.1)
        fuel = fuel_line + fuel_tr + hold_rate * t_hold
        total_t = t_line + t_tr + t_hold
        if abs(v_c - v_keep) <= 1e-9:
            option: PassOption = "keep"
        else:
            option = "accelerate" if v_c > v_keep else "decelerate"
        out.append(
            PassCandidate(option, v_c, t_s + t_line, w, prof, fuel, fuel + pag.time_weight_g_per_s * total_t)
        )
    return out


def choose_pass(candidates: Sequence[PassCandidate]) -> PassCandidate | None:
    """Keep the speed if that arrives in green; otherwise the cheapest candidate (fuel plus time weight)."""
    if not candidates:
        return None
    for c in candidates:
        if c.option == "keep":
            return c
    return min(candidates, key=lambda c: c.cost_g)


def keep_profile(speed_mps: float, accel_mps2: float, params: ControllerParams) -> JerkProfile:
    """Keeping the speed: the acceleration brought to zero at the jerk limit, then the speed held."""
    v_keep = max(settle_speed_mps(speed_mps, accel_mps2, params.jerk_limit_mps3), 0.0)
    return cruise_profile(speed_mps, accel_mps2, v_keep, params, params.comfort_accel_mps2)


def can_clear_yellow(
    distance_m: float,
    t_s: float,
    speed_mps: float,
    accel_mps2: float,
    yellow_end_s: float,
    vehicle_length_m: float,
    params: ControllerParams,
    margin_s: float,
) -> bool:
    """Whether, keeping its speed, the ego's rear passes the stop line at least ``margin_s`` before the yellow
    ends."""
    prof = keep_profile(speed_mps, accel_mps2, params)
    return t_s + prof.time_at_distance(distance_m + vehicle_length_m) <= yellow_end_s - margin_s


def can_stop_comfortably(
    distance_m: float, speed_mps: float, accel_mps2: float, params: ControllerParams
) -> bool:
    """Whether a jerk-limited stop within the comfort deceleration ends before the stop line."""
    d = stop_distance_m(speed_mps, accel_mps2, params.comfort_decel_mps2, params.jerk_limit_mps3)
    return d <= distance_m


def plan_pass(
    distance_m: float,
    t_s: float,
    speed_mps: float,
    accel_mps2: float,
    speed_limit_mps: float,
    msg: SpatMessage,
    params: ControllerParams,
    pag: PassAtGreenParams,
    fuel_model: FuelModel,
    v_after_mps: float,
    *,
    vehicle_length_m: float,
    accel_max_mps2: float | None = None,
    grade_rad: float = 0.0,
) -> PassCandidate | None:
    """The pass PaG commits to, or ``None`` if the ego cannot pass in green.

    In order: keep the speed if that arrives in a green window with the margins; else, if the ego cannot stop
    comfortably before the line and, keeping its speed, its rear clears the line ``yellow_clear_margin_s``
    before the current (or imminent) yellow ends, keep the speed through the yellow; else the cheapest
    candidate.
    """
    windows = green_windows(msg, t_s, pag.max_windows, pag.assumed_green_s)
    cands = pass_candidates(
        distance_m,
        t_s,
        speed_mps,
        accel_mps2,
        speed_limit_mps,
        windows,
        params,
        pag,
        fuel_model,
        v_after_mps,
        accel_max_mps2=accel_max_mps2,
        grade_rad=grade_rad,
    )
    best = choose_pass(cands)
    if best is not None and best.option == "keep":
        return best
    y_end: float | None = None
    if msg.state == "Y":
        y_end = msg.min_end_time_s
    elif msg.state == "G" and windows:
        y_end = yellow_end_s(msg, windows[0])
    if (
        y_end is not None
        and not can_stop_comfortably(distance_m, speed_mps, accel_mps2, params)
        and can_clear_yellow(
            distance_m, t_s, speed_mps, accel_mps2, y_end, vehicle_length_m, params, pag.yellow_clear_margin_s
        )
    ):
        prof = keep_profile(speed_mps, accel_mps2, params)
        t_line = prof.time_at_distance(distance_m)
        fuel, cost = profile_cost_g(
            prof, fuel_model, t_line, pag.time_weight_g_per_s, grade_rad, pag.cost_dt_s
        )
        window = windows[0] if msg.state == "G" and windows else (t_s, msg.min_end_time_s)
        return PassCandidate("keep", prof.end_speed_mps, t_s + t_line, window, prof, fuel, cost)
    return best


def arrival_acceptable(
    arrival_s: float,
    rear_clear_s: float,
    msg: SpatMessage,
    t_s: float,
    pag: PassAtGreenParams,
) -> bool:
    """Whether a running plan's arrival still suits the latest SPaT: inside a green by ``keep_margin_s``, or,
    near the end of the green or on yellow, with the rear clearing the line ``yellow_clear_margin_s`` before
    red."""
    if msg.state == "Y" and rear_clear_s <= msg.min_end_time_s - pag.yellow_clear_margin_s:
        return True  # clears the current yellow
    for w in green_windows(msg, t_s, pag.max_windows, pag.assumed_green_s):
        if arrival_s < w[0] + pag.keep_margin_s:
            continue
        if arrival_s <= w[1] - pag.keep_margin_s:
            return True
        y_end = yellow_end_s(msg, w)
        if y_end is not None and rear_clear_s <= y_end - pag.yellow_clear_margin_s:
            return True
    return False


# ---- the mode ------------------------------------------------------------------------------------------
class PassAtGreen:
    """The Pass-at-Green mode: active while a pass in green of the nearest signal in SPaT range is
    feasible."""

    name = "pass-at-green"

    def __init__(
        self,
        params: ControllerParams,
        vehicle: VehicleParams,
        reference: SpeedReference | None = None,
        pag: PassAtGreenParams | None = None,
        fuel_model: FuelModel | None = None,
        limits: SpeedLimitMap | None = None,
    ) -> None:
        self.params = params
        self.vehicle = vehicle
        self.reference = reference
        self.pag = pag or PassAtGreenParams()
        self.fuel_model = fuel_model or get_fuel_model(DEFAULT_FUEL_MODEL, vehicle)
        self.limits = limits
        """Speed limits ahead from the map; without it, the limit at the ego holds up to the line."""
        self.reset()

    def reset(self) -> None:
        """Forget the plan, the signal and the plan count."""
        self._forget(None)
        self.plans_made = 0
        """Plans committed to since the last reset (a measure of re-planning)."""

    def _forget(self, signal_id: str | None) -> None:
        self._signal_id = signal_id
        self._plan: PassCandidate | None = None
        self._tracker: PlanTracker | None = None
        self._plan_times: tuple[float, float] | None = None
        """The plan's (front at the line, rear clear of it) [s], fixed for a plan: computed once."""
        self._d0_m = 0.0
        self._last_fail_s: float | None = None

    @property
    def plan(self) -> PassCandidate | None:
        """The pass being followed, if any."""
        return self._plan if self._tracker is not None else None

    def _inactive(self, obs: Observation, reason: str) -> Decision:
        self._plan = None
        self._tracker = None
        self._plan_times = None
        return Decision(accel_mps2=0.0, speed_mps=obs.speed_mps, applies=False, reason=reason)

    def _after_speed(self, obs: Observation, distance_m: float) -> float:
        """Speed to return to after the line: the reference there, else the current speed (at least the
        minimum pass speed), never above the limit [m/s]."""
        if self.reference is not None:
            v = float(self.reference.speed_at(obs.s_m + distance_m + 1.0))
        else:
            v = max(obs.speed_mps, self.pag.min_pass_speed_mps)
        return min(max(v, self.pag.min_pass_speed_mps), obs.speed_limit_mps)

    def _plan_ok(self, obs: Observation, msg: SpatMessage) -> bool:
        tr = self._tracker
        if tr is None or self._plan is None:
            return False
        pos = self._d0_m - msg.distance_m
        if not tr.on_track(obs.t_s, pos, obs.speed_mps, self.pag.tracking):
            return False
        times = self._plan_times
        if times is None:
            arrival = tr.t0_s + tr.profile.time_at_distance(self._d0_m)
            rear = tr.t0_s + tr.profile.time_at_distance(self._d0_m + self.vehicle.length_m)
            times = self._plan_times = (arrival, rear)
        return arrival_acceptable(times[0], times[1], msg, obs.t_s, self.pag)

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Follow the pass plan for the nearest signal, planning it when needed; inactive if no pass is
        feasible."""
        msg = obs.spat[0] if obs.spat else None
        if msg is None or msg.distance_m <= 0.0:
            self._forget(None)
            return self._inactive(obs, "no signal ahead in SPaT range")
        if msg.signal_id != self._signal_id:
            self._forget(msg.signal_id)
        if self._tracker is not None and not self._plan_ok(obs, msg):
            self._tracker = None
            self._plan_times = None
            self._last_fail_s = None
        if self._tracker is None:
            if (
                self._last_fail_s is not None
                and obs.t_s - self._last_fail_s < self.pag.recheck_period_s - 1e-9
            ):
                return self._inactive(obs, "no feasible pass")
            plan = plan_pass(
                msg.distance_m,
                obs.t_s,
                obs.speed_mps,
                obs.accel_mps2,
                lowest_limit_mps(obs, msg.distance_m, self.limits),
                msg,
                self.params,
                self.pag,
                self.fuel_model,
                self._after_speed(obs, msg.distance_m),
                vehicle_length_m=self.vehicle.length_m,
                accel_max_mps2=accel_limit_mps2(
                    self.params, self.vehicle, obs.speed_limit_mps, obs.grade_rad
                ),
                grade_rad=obs.grade_rad,
            )
            if plan is None:
                self._last_fail_s = obs.t_s
                return self._inactive(obs, "no feasible pass")
            self._last_fail_s = None
            self._plan = plan
            self.plans_made += 1
            self._tracker = PlanTracker(plan.profile, obs.t_s, 0.0)
            self._plan_times = None
            self._d0_m = msg.distance_m
        assert self._plan is not None and self._tracker is not None
        v, a = self._tracker.command(
            obs.t_s,
            self._d0_m - msg.distance_m,
            obs.speed_mps,
            self.params.control_period_s,
            self.pag.tracking,
        )
        a = min(max(a, -self.params.comfort_decel_mps2), self.params.comfort_accel_mps2)
        p = self._plan
        return Decision(
            accel_mps2=a,
            speed_mps=v,
            reason=f"{p.option} to {p.target_speed_mps:.1f} m/s, at the line at t = {p.arrival_time_s:.1f} s",
        )
