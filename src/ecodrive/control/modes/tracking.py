"""Following a planned profile: the tracker's feedback on the plan's time and distance, and the price of a profile (fuel plus time)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ecodrive.control.modes.profiles import JerkProfile
from ecodrive.vehicle.fuel import FuelModel


# ---- cost --------------------------------------------------------------------------------------------------
def profile_cost_g(
    profile: JerkProfile,
    fuel_model: FuelModel,
    t_end_s: float,
    time_weight_g_per_s: float,
    grade_rad: float = 0.0,
    dt_s: float = 0.1,
) -> tuple[float, float]:
    """(fuel [g], fuel + time weight x duration [g]) of a profile over [0, t_end], at a constant grade.

    The fuel rate is evaluated at the middle of each interval of ``dt_s`` (the midpoint rule, as the DP does
    per stage); the last interval is shortened to end at ``t_end_s``.
    """
    if t_end_s <= 0.0:
        return 0.0, 0.0
    n = max(math.ceil(t_end_s / dt_s - 1e-9), 1)
    edges = np.minimum(np.arange(n + 1) * dt_s, t_end_s)
    widths = np.diff(edges)
    _, v, a = profile.sample((edges[:-1] + edges[1:]) / 2)
    fuel = float(np.sum(fuel_model.rate_g_s(v, a, grade_rad) * widths))
    return fuel, fuel + time_weight_g_per_s * t_end_s


# ---- tracking ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrackingParams:
    """How a mode follows its planned profile and when it plans again."""

    speed_gain_per_s: float = 0.5
    """Feedback on the speed error [1/s]: with the position gain, a well-damped second-order error
    response."""
    position_gain_per_s2: float = 0.1
    """Feedback on the distance error [1/s^2]."""
    replan_distance_error_m: float = 1.0
    """Plan again when the ego is this far ahead of or behind the plan [m]."""
    replan_speed_error_mps: float = 0.5
    """Plan again when the ego's speed is this far from the plan's [m/s]."""


@dataclass(frozen=True)
class PlanTracker:
    """A planned profile anchored in time and space: ``profile`` started at ``t0_s`` with the ego at
    ``s0_m``."""

    profile: JerkProfile
    """The plan."""
    t0_s: float
    """Time the plan starts [s]."""
    s0_m: float
    """Ego position (route coordinate) at the plan's start [m]."""

    def errors(self, t_s: float, s_m: float, speed_mps: float) -> tuple[float, float]:
        """(distance error [m], speed error [m/s]) of the ego with respect to the plan (positive: plan is
        ahead)."""
        s_plan, v_plan, _ = self.profile.state_at(t_s - self.t0_s)
        return s_plan - (s_m - self.s0_m), v_plan - speed_mps

    def on_track(self, t_s: float, s_m: float, speed_mps: float, tracking: TrackingParams) -> bool:
        """Whether the tracking errors are within the re-planning thresholds."""
        e_s, e_v = self.errors(t_s, s_m, speed_mps)
        return abs(e_s) <= tracking.replan_distance_error_m and abs(e_v) <= tracking.replan_speed_error_mps

    def command(
        self, t_s: float, s_m: float, speed_mps: float, dt_s: float, tracking: TrackingParams
    ) -> tuple[float, float]:
        """(speed at the end of this period [m/s], acceleration for this period [m/s^2]).

        The feed-forward is the plan's mean acceleration over the period (exact for the plan's speed), plus
        the feedback on the errors.
        """
        tau = t_s - self.t0_s
        v_next = self.profile.speed_at(tau + dt_s)
        s_plan, v_plan, _ = self.profile.state_at(tau)  # (what errors() evaluates)
        a_ff = (v_next - v_plan) / dt_s
        e_s, e_v = s_plan - (s_m - self.s0_m), v_plan - speed_mps
        return v_next, a_ff + tracking.speed_gain_per_s * e_v + tracking.position_gain_per_s2 * e_s
