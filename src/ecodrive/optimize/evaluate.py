"""Pricing a given speed profile on a route (fuel, time) and the drive-at-the-limit reference the DP is compared against."""

from __future__ import annotations

import numpy as np

from ecodrive.optimize.config import DPConfig
from ecodrive.optimize.eco_cruise import EcoCruiseProblem, build_problem
from ecodrive.optimize.profile import SpeedProfile
from ecodrive.route import Route
from ecodrive.vehicle.fuel import FuelModel
from ecodrive.vehicle.params import VehicleParams


def drive_at_limit_reference(
    route: Route,
    vehicle: VehicleParams,
    fuel_model: FuelModel,
    config: DPConfig | None = None,
    *,
    stop_at_signals: bool = True,
    stop_at_stop_signs: bool = True,
    s_start_m: float = 0.0,
    s_end_m: float | None = None,
    v_start_mps: float = 0.0,
    v_end_mps: float = 0.0,
) -> SpeedProfile:
    """A feasible comparison profile on the DP's grid: accelerate at the comfort (or traction) limit up to the
    speed limit, hold it, and brake at the comfort deceleration as late as the next lower limit or stop
    allows. Its ``cost`` uses the same stage cost and time weight as the DP."""
    problem = build_problem(
        route,
        vehicle,
        fuel_model,
        config,
        stop_at_signals=stop_at_signals,
        stop_at_stop_signs=stop_at_stop_signs,
        s_start_m=s_start_m,
        s_end_m=s_end_m,
        v_start_mps=v_start_mps,
        v_end_mps=v_end_mps,
    )
    return problem.drive_at_limit()


def evaluate_profile(
    problem: EcoCruiseProblem, v_nodes_mps: np.ndarray, time_weight_g_per_s: float | None = None
) -> SpeedProfile:
    """Cost (and times, fuel) of any speed sequence on the problem's nodes, with the DP's stage cost."""
    return problem.evaluate(v_nodes_mps, time_weight_g_per_s)
