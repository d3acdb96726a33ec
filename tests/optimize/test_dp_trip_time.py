"""A trip-time budget is met by bisection on the time weight; a tighter budget costs more fuel."""

from __future__ import annotations

import pytest

from ecodrive.errors import InfeasibleProblem
from ecodrive.optimize import DPConfig, build_problem, solve_eco_cruise

SEGMENTS = [
    {"length_m": 500.0, "speed_limit_kmh": 70.0},
    {"length_m": 500.0, "speed_limit_kmh": 70.0, "end_elevation_m": 15.0},
]


@pytest.fixture(scope="module")
def problem(route_factory, car, paper):
    return build_problem(route_factory(SEGMENTS, stops=[500.0]), car, paper, DPConfig())


def test_budget_is_met_within_the_tolerance(problem):
    slowest = problem.solve(0.0).trip_time_s  # least fuel, no price on time
    fastest = problem.drive_at_limit().trip_time_s
    tol = problem.config.trip_time_tol_s
    fuels = []
    for budget in (slowest - 10.0, 0.5 * (slowest + fastest), fastest + 3.0):
        prof = problem.solve_for_trip_time(budget)
        assert budget - tol <= prof.trip_time_s <= budget
        assert prof.time_weight_g_per_s > 0
        fuels.append(prof.fuel_g)
    assert fuels[0] < fuels[1] < fuels[2]  # tighter budgets cost more fuel


def test_loose_budget_gives_the_least_fuel_profile(problem):
    least = problem.solve(0.0)
    prof = problem.solve_for_trip_time(least.trip_time_s + 60.0)
    assert prof.fuel_g == pytest.approx(least.fuel_g)
    assert prof.time_weight_g_per_s == 0.0


def test_impossible_budget_is_infeasible(problem):
    fastest = problem.drive_at_limit().trip_time_s
    with pytest.raises(InfeasibleProblem) as info:
        problem.solve_for_trip_time(0.8 * fastest)
    assert info.value.constraint == "trip time budget"
    assert info.value.position_m == pytest.approx(1000.0)


def test_solve_eco_cruise_accepts_a_budget(route_factory, car, paper):
    route = route_factory(SEGMENTS, stops=[500.0])
    prof = solve_eco_cruise(route, car, paper, trip_time_s=100.0)
    assert 100.0 - DPConfig().trip_time_tol_s <= prof.trip_time_s <= 100.0
