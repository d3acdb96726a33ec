"""The Eco-Cruise DP's configuration: resolution, cost weight and comfort limits, and the largest grid it may
make."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ecodrive.defaults import COMFORT_ACCEL_MPS2, COMFORT_DECEL_MPS2, DEFAULT_TIME_WEIGHT_G_PER_S
from ecodrive.errors import ProblemTooLarge
from ecodrive.scenario import ControllerSpec


@dataclass(frozen=True)
class DPConfig:
    """Resolution, cost weight and comfort limits of the Eco-Cruise DP."""

    ds_m: float = 2.0
    """Longest stage [m]: 2 m resolves a comfort start from rest (0 -> 2.4 m/s in the first stage) and keeps
    arlington at ~3,400 stages; halving it changes the cost by well under 0.5 % (tests/optimize)."""
    dv_mps: float = 0.1
    """Speed resolution [m/s]: 0.1 m/s (0.22 mph) is below what a driver or a speed controller resolves."""
    time_weight_g_per_s: float = DEFAULT_TIME_WEIGHT_G_PER_S
    """Time weight w of the cost fuel + w x time [g/s] (ignored with a trip-time budget). See
    :data:`DEFAULT_TIME_WEIGHT_G_PER_S` for the choice of the default."""
    comfort_accel_mps2: float = COMFORT_ACCEL_MPS2
    """Comfort acceleration limit [m/s^2]."""
    comfort_decel_mps2: float = COMFORT_DECEL_MPS2
    """Comfort deceleration limit, a positive number [m/s^2]."""
    trip_time_tol_s: float = 0.5
    """With a trip-time budget T, the bisection stops once the trip time lies in [T - tol, T] [s]."""
    max_bisection_steps: int = 60
    """Most DP solves the trip-time bisection may use."""

    def __post_init__(self) -> None:
        for name in ("ds_m", "dv_mps", "comfort_accel_mps2", "comfort_decel_mps2", "trip_time_tol_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"DPConfig.{name} must be a positive number, got {value!r}")
        w = self.time_weight_g_per_s
        if not (isinstance(w, int | float) and math.isfinite(w) and w >= 0):
            raise ValueError(f"DPConfig.time_weight_g_per_s must be >= 0, got {w!r}")
        if self.max_bisection_steps < 1:
            raise ValueError("DPConfig.max_bisection_steps must be >= 1")

    @classmethod
    def from_controller_spec(cls, spec: ControllerSpec) -> DPConfig:
        """The DP settings of a scenario's ``[controller]`` table."""
        return cls(
            ds_m=spec.ds_m,
            dv_mps=spec.dv_mps,
            time_weight_g_per_s=spec.time_weight_g_per_s,
            comfort_accel_mps2=spec.comfort_accel_mps2,
            comfort_decel_mps2=spec.comfort_decel_mps2,
        )


MAX_DP_STATES = 50_000_000
"""Largest DP grid (nodes x grid speeds) ecodrive sets up: its value, policy and band arrays then take about 1.2 GB
(arlington at ds = 1 m, dv = 0.05 m/s has 2.8 million states) [-]."""


def check_grid_size(length_m: float, n_breaks: int, top_speed_mps: float, cfg: DPConfig) -> None:
    """Refuse a grid larger than :data:`MAX_DP_STATES` before allocating it."""
    n_nodes = math.ceil(length_m / cfg.ds_m) + n_breaks
    n_speeds = math.floor(top_speed_mps / cfg.dv_mps) + 2
    if n_nodes * n_speeds > MAX_DP_STATES:
        raise ProblemTooLarge(
            f"the Eco-Cruise DP grid would have {n_nodes:,} nodes x {n_speeds:,} speeds = {n_nodes * n_speeds:,} "
            f"states, more than {MAX_DP_STATES:,} (ds_m = {cfg.ds_m:g} m over {length_m:,.0f} m, "
            f"dv_mps = {cfg.dv_mps:g} m/s up to {top_speed_mps:.1f} m/s): raise ds_m or dv_mps"
        )
