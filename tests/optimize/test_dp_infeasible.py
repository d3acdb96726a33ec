"""Problems without a feasible profile raise InfeasibleProblem naming the constraint and the position."""

from __future__ import annotations

import pytest

from ecodrive.errors import InfeasibleProblem
from ecodrive.optimize import DPConfig, solve_eco_cruise
from ecodrive.vehicle.fuel import get_fuel_model


def test_grade_the_traction_limit_cannot_climb(route_factory, car):
    """A 1 kN car cannot hold a 10 % grade (1.56 kN of weight alone): it rolls to a stop on the climb."""
    weak = car.replace(max_tractive_force_n=1_000.0)
    route = route_factory(
        [
            {"length_m": 300.0, "speed_limit_kmh": 50.0},
            {"length_m": 900.0, "speed_limit_kmh": 50.0, "end_elevation_m": 90.0},
            {"length_m": 300.0, "speed_limit_kmh": 50.0, "end_elevation_m": 90.0},
        ]
    )
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, weak, get_fuel_model("paper", weak))
    assert info.value.constraint == "traction power limit"
    assert 300.0 < info.value.position_m < 1200.0
    assert "10.0 %" in str(info.value)


def test_the_same_climb_is_feasible_for_the_real_car(route_factory, car, paper):
    route = route_factory(
        [
            {"length_m": 300.0, "speed_limit_kmh": 50.0},
            {"length_m": 900.0, "speed_limit_kmh": 50.0, "end_elevation_m": 90.0},
            {"length_m": 300.0, "speed_limit_kmh": 50.0, "end_elevation_m": 90.0},
        ]
    )
    assert solve_eco_cruise(route, car, paper).trip_time_s > 0


def test_speed_limit_below_the_speed_grid(route_factory, car, paper):
    route = route_factory(
        [
            {"length_m": 300.0, "speed_limit_kmh": 50.0},
            {"length_m": 100.0, "speed_limit_kmh": 0.5},
            {"length_m": 300.0, "speed_limit_kmh": 50.0},
        ]
    )
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, DPConfig(dv_mps=0.5))
    assert info.value.constraint == "speed limit below the speed grid"
    assert info.value.position_m == 300.0
    # A grid fine enough for 0.14 m/s crawls through.
    prof = solve_eco_cruise(route, car, paper, DPConfig(dv_mps=0.05, time_weight_g_per_s=0.0))
    assert prof.speed_at(350.0) <= 0.5 / 3.6


def test_stop_too_close_for_the_comfort_deceleration(route_factory, car, paper):
    """From 15 m/s, stopping takes 56 m at 2 m/s^2; the STOP sign is 40 m ahead."""
    route = route_factory([{"length_m": 300.0, "speed_limit_kmh": 60.0}], stops=[40.0])
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, v_start_mps=15.0)
    assert info.value.constraint == "mandatory stop"
    assert info.value.position_m == 40.0
    # With 4 m/s^2 (28 m) it can.
    prof = solve_eco_cruise(route, car, paper, DPConfig(comfort_decel_mps2=4.0), v_start_mps=15.0)
    assert prof.speed_at(40.0) == 0.0


def test_lower_speed_limit_too_close_to_meet(route_factory, car, paper):
    route = route_factory(
        [{"length_m": 30.0, "speed_limit_kmh": 72.0}, {"length_m": 300.0, "speed_limit_kmh": 18.0}]
    )
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, v_start_mps=20.0)
    assert info.value.constraint == "speed limit"
    assert info.value.position_m == 30.0


def test_start_speed_above_the_limit(route_factory, car, paper):
    route = route_factory([{"length_m": 300.0, "speed_limit_kmh": 36.0}])
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, v_start_mps=12.0)
    assert info.value.constraint == "speed limit"
    assert info.value.position_m == 0.0


def test_end_speed_out_of_reach(route_factory, car, paper):
    """Reaching 19 m/s needs 120 m at 1.5 m/s^2; the problem is 30 m long."""
    route = route_factory([{"length_m": 30.0, "speed_limit_kmh": 72.0}])
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, v_end_mps=19.0)
    assert info.value.constraint == "end speed"
    assert info.value.position_m == 30.0


def test_grid_too_coarse_to_pull_away(route_factory, car, paper):
    """With 0.5 m stages, 1.5 m/s^2 reaches 1.22 m/s from rest: no step of a 2 m/s grid."""
    route = route_factory([{"length_m": 100.0, "speed_limit_kmh": 72.0}])
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, DPConfig(ds_m=0.5, dv_mps=2.0))
    assert info.value.constraint == "comfort acceleration"
    assert info.value.position_m == 0.5


def test_nonzero_end_speed_at_a_stop(route_factory, car, paper):
    route = route_factory([{"length_m": 300.0, "speed_limit_kmh": 50.0}], stops=[200.0])
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, s_end_m=200.0, v_end_mps=5.0)
    assert info.value.constraint == "mandatory stop"
    assert info.value.position_m == 200.0


def test_bad_arguments_are_value_errors(route_factory, car, paper):
    route = route_factory([{"length_m": 300.0, "speed_limit_kmh": 50.0}])
    with pytest.raises(ValueError, match="s_start_m"):
        solve_eco_cruise(route, car, paper, s_start_m=200.0, s_end_m=100.0)
    with pytest.raises(ValueError, match="v_start_mps"):
        solve_eco_cruise(route, car, paper, v_start_mps=-1.0)
    with pytest.raises(ValueError, match="ds_m"):
        DPConfig(ds_m=0.0)


def test_stop_at_the_end_out_of_reach_names_the_stop(route_factory, car, paper):
    route = route_factory([{"length_m": 300.0, "speed_limit_kmh": 60.0}], stops=[200.0])
    with pytest.raises(InfeasibleProblem) as info:
        solve_eco_cruise(route, car, paper, s_start_m=170.0, s_end_m=200.0, v_start_mps=15.0)
    assert info.value.constraint == "mandatory stop"
    assert info.value.position_m == 200.0
