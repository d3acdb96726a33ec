"""Every constraint of the Eco-Cruise problem holds at every stage of the DP's profile."""

from __future__ import annotations

import numpy as np
import pytest

from ecodrive.optimize import DPConfig, build_problem, drive_at_limit_reference, solve_eco_cruise
from ecodrive.vehicle.dynamics import max_tractive_force_n, tractive_force_n
from ecodrive.vehicle.fuel import get_fuel_model


@pytest.mark.parametrize("stop_at_signals", [True, False])
def test_arlington_profile_respects_every_constraint(arlington, car, paper, check_feasible, stop_at_signals):
    cfg = DPConfig()
    prof = solve_eco_cruise(arlington, car, paper, cfg, stop_at_signals=stop_at_signals)
    stops = sorted(
        [st.position_m for st in arlington.stop_signs]
        + ([sig.position_m for sig in arlington.signals] if stop_at_signals else [])
    )
    check_feasible(prof, arlington, car, cfg, stops)
    assert prof.s_m[0] == 0.0 and prof.s_m[-1] == pytest.approx(arlington.length_m)
    assert np.max(np.diff(prof.s_m)) <= cfg.ds_m + 1e-9
    # The profile moves between stops (no node at rest except the start, the end and the stops).
    at_rest = prof.s_m[prof.v_mps == 0.0]
    np.testing.assert_allclose(at_rest, sorted([0.0, *stops, arlington.length_m]))


def test_weak_car_on_a_climb_stays_within_the_traction_limit(route_factory, car, check_feasible):
    """A 45 kW, 3 kN car on an 8 % climb with a high price of time: the traction limit binds and holds."""
    weak = car.replace(max_power_w=45_000.0, max_tractive_force_n=3_000.0)
    route = route_factory(
        [
            {"length_m": 200.0, "speed_limit_kmh": 90.0},
            {"length_m": 600.0, "speed_limit_kmh": 90.0, "end_elevation_m": 48.0},
            {"length_m": 200.0, "speed_limit_kmh": 90.0, "end_elevation_m": 48.0},
        ]
    )
    cfg = DPConfig(time_weight_g_per_s=3.0)
    prof = solve_eco_cruise(route, weak, get_fuel_model("paper", weak), cfg)
    check_feasible(prof, route, weak, cfg, [])
    s, v = prof.s_m, prof.v_mps
    vh = np.maximum(v[:-1], v[1:])
    a = prof.a_mps2[:-1]
    usage = tractive_force_n(weak, vh, a, route.grade_rad(0.5 * (s[:-1] + s[1:]))) / max_tractive_force_n(
        weak, vh
    )
    # The limit is active (pulling away, where 3 kN is less than the comfort acceleration needs), so the check
    # above has teeth.
    assert usage.max() > 0.97
    assert prof.a_mps2[0] < 1.45


def test_sub_problem_meets_its_start_and_end_speeds(route_factory, car, paper, check_feasible):
    """An Eco-Departure-like piece: from 7.33 m/s at 120 m to 11.17 m/s at 430 m, with a STOP sign in
    between."""
    route = route_factory([{"length_m": 600.0, "speed_limit_kmh": 50.0}], stops=[300.0])
    cfg = DPConfig()
    prof = solve_eco_cruise(
        route, car, paper, cfg, s_start_m=120.0, s_end_m=430.0, v_start_mps=7.33, v_end_mps=11.17
    )
    assert prof.s_m[0] == 120.0 and prof.s_m[-1] == 430.0
    check_feasible(prof, route, car, cfg, [300.0], v_start_mps=7.33, v_end_mps=11.17)


def test_stop_at_the_end_of_a_sub_problem(route_factory, car, paper, check_feasible):
    """An Eco-Stop-like piece that ends at a STOP sign; a signal before it is ignored without
    stop_at_signals."""
    route = route_factory([{"length_m": 600.0, "speed_limit_kmh": 60.0}], stops=[500.0], signals=[250.0])
    cfg = DPConfig()
    prof = solve_eco_cruise(
        route, car, paper, cfg, stop_at_signals=False, s_start_m=100.0, s_end_m=500.0, v_start_mps=15.0
    )
    check_feasible(prof, route, car, cfg, [500.0], v_start_mps=15.0)
    assert prof.speed_at(250.0) > 5.0


def test_reference_profile_is_feasible_and_drives_at_the_limit(arlington, car, paper, check_feasible):
    cfg = DPConfig()
    ref = drive_at_limit_reference(arlington, car, paper, cfg, stop_at_signals=False)
    stops = [st.position_m for st in arlington.stop_signs]
    check_feasible(ref, arlington, car, cfg, stops)
    problem = build_problem(arlington, car, paper, cfg, stop_at_signals=False)
    grid_limit = np.floor(problem.speed_limit_mps / cfg.dv_mps + 1e-9) * cfg.dv_mps
    # Away from stops and limit changes the reference sits on the highest grid speed below the limit.
    assert np.mean(np.isclose(ref.v_mps, grid_limit)) > 0.85
    eco = solve_eco_cruise(arlington, car, paper, cfg, stop_at_signals=False)
    assert ref.trip_time_s < eco.trip_time_s
