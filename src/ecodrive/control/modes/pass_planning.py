"""Pass-at-Green's planner: the candidate passes in each green window, their price (fuel over a common distance, time, the Transition State back to the reference) and the choice of the cheapest feasible one."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ecodrive.control.modes.profiles import JerkProfile, settle_speed_mps
from ecodrive.control.modes.tracking import TrackingParams, profile_cost_g
from ecodrive.control.modes.transition import transition_duration_s, transition_samples
from ecodrive.control.modes.v2i_common import (
    Window,
    bisect_decreasing,
    can_clear_yellow,
    can_stop_comfortably,
    cruise_profile,
    green_windows,
    keep_profile,
    yellow_end_s,
)
from ecodrive.control.types import (
    ControllerParams,
    SpatMessage,
)
from ecodrive.defaults import DEFAULT_TIME_WEIGHT_G_PER_S
from ecodrive.vehicle.fuel import FuelModel

PassOption = Literal["accelerate", "keep", "decelerate"]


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
