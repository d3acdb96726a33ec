"""What the V2I modes (Pass-at-Green, Eco-Approach, Eco-Stop) share: the speed limits ahead, the green windows a
SPaT message announces, the acceleration the powertrain allows, and the tests of a yellow."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from ecodrive.control.modes.profiles import JerkProfile, settle_speed_mps, speed_change, stop_distance_m
from ecodrive.control.types import (
    ControllerParams,
    Observation,
    SpatMessage,
)
from ecodrive.vehicle.dynamics import accel_limits_mps2
from ecodrive.vehicle.params import VehicleParams

Window = tuple[float, float]
"""A green interval (start, end) in absolute time [s]."""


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
