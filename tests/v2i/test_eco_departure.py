"""Eco-Departure: a smooth acceleration from rest to the Eco-Cruise speed, within 2 % of the DP optimum of the same
manoeuvre (the project's Eco-Cruise DP, ecodrive.optimize, with the same fuel model and time weight)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ecodrive.control.modes.eco_departure import (
    EcoDeparture,
    EcoDepartureParams,
    departure_candidates,
    plan_departure,
)
from ecodrive.control.types import ControllerParams
from ecodrive.optimize import DEFAULT_TIME_WEIGHT_G_PER_S, DPConfig
from ecodrive.optimize.eco_cruise import build_problem
from ecodrive.route import Route
from ecodrive.scenario import scenario_from_dict
from ecodrive.vehicle.dynamics import step
from ecodrive.vehicle.fuel import get_fuel_model
from ecodrive.vehicle.params import VehicleParams

from .harness import DT_S, ConstantReference, observation

PARAMS = ControllerParams()
CAR = VehicleParams()
FUEL = get_fuel_model("paper", CAR)


def _flat_route(length_m: float, limit_mph: float) -> Route:
    data = {
        "name": "departure",
        "route": {
            "lanes_per_direction": 1,
            "start_elevation_m": 0.0,
            "segments": [{"length_m": length_m, "speed_limit_mph": limit_mph}],
            "stop_signs": [],
            "signals": [],
        },
    }
    return Route.from_scenario(scenario_from_dict(data))


@pytest.mark.parametrize("time_weight", [DEFAULT_TIME_WEIGHT_G_PER_S, 0.25])
@pytest.mark.parametrize(("target_mps", "limit_mph"), [(11.0, 25.0), (15.5, 35.0), (20.0, 45.0)])
def test_departure_is_within_two_percent_of_the_dp_optimum(
    target_mps: float, limit_mph: float, time_weight: float
) -> None:
    dep = EcoDepartureParams(time_weight_g_per_s=time_weight)
    plan = plan_departure(0.0, 0.0, target_mps, PARAMS, dep, FUEL)
    length = 2.0 * math.ceil(plan.horizon_m / 2.0) + 20.0  # the whole speed-up plus a stretch at the target
    config = DPConfig(
        time_weight_g_per_s=time_weight,
        comfort_accel_mps2=PARAMS.comfort_accel_mps2,
        comfort_decel_mps2=PARAMS.comfort_decel_mps2,
    )
    problem = build_problem(
        _flat_route(length, limit_mph),
        CAR,
        FUEL,
        config,
        stop_at_signals=False,
        stop_at_stop_signs=False,
        v_start_mps=0.0,
        v_end_mps=target_mps,
    )
    optimum = problem.solve()
    prof = plan.profile
    v_nodes = np.array([prof.speed_at(prof.time_at_distance(float(x))) for x in problem.s_m])
    assert not problem.violations(v_nodes), "the departure breaks a constraint of the DP problem"
    ours = problem.evaluate(v_nodes)
    assert ours.cost <= 1.02 * optimum.cost, f"{ours.cost:.2f} g vs the DP's {optimum.cost:.2f} g"


def test_takes_the_cheapest_candidate() -> None:
    dep = EcoDepartureParams()
    cands = departure_candidates(0.0, 0.0, 15.0, PARAMS, dep, FUEL)
    best = plan_departure(0.0, 0.0, 15.0, PARAMS, dep, FUEL)
    assert best.cost_g == min(c.cost_g for c in cands)
    assert len({c.horizon_m for c in cands}) == 1, "candidates priced over different distances"


def test_accelerates_smoothly_from_rest_to_the_reference_speed() -> None:
    target = 13.4
    mode = EcoDeparture(PARAMS, CAR, ConstantReference(target))
    t, s, v, a = 0.0, 0.0, 0.0, 0.0
    cmds, speeds = [], []
    for _ in range(400):
        rec = mode.decide(observation(t, s, v, a, 20.0))
        cmds.append(rec.accel_mps2)
        speeds.append(v)
        s, v, a = step(CAR, s, v, rec.accel_mps2, 0.0, DT_S)
        t += DT_S
    cmd = np.array(cmds)
    assert mode.decide(observation(t, s, v, a, 20.0)).finished
    assert v == pytest.approx(target, abs=1e-3)
    assert max(speeds) <= target + 1e-3, "overshoot"
    assert np.all(cmd >= -1e-3), "braked during a departure"
    assert np.all(cmd <= PARAMS.comfort_accel_mps2 + 1e-9)
    assert np.max(np.abs(np.diff(cmd))) / DT_S <= PARAMS.jerk_limit_mps3 + 1e-6
    assert mode.plans_made == 1


def test_departs_to_the_reference_capped_by_the_speed_limit() -> None:
    mode = EcoDeparture(PARAMS, CAR, ConstantReference(25.0))
    mode.decide(observation(0.0, 0.0, 0.0, 0.0, 15.0))
    assert mode.plan is not None and mode.plan.target_speed_mps == pytest.approx(15.0)
