"""The DP finds the least-cost profile: against a brute-force recursion, the drive-at-the-limit reference,
random feasible profiles, the analytic cruise speed, and a finer grid."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ecodrive.optimize import DPConfig, build_problem, drive_at_limit_reference, solve_eco_cruise
from ecodrive.vehicle.dynamics import max_tractive_force_n, tractive_force_n
from ecodrive.vehicle.fuel import get_fuel_model

TINY_SEGMENTS = [
    {"length_m": 60.0, "speed_limit_kmh": 40.0},
    {"length_m": 90.0, "speed_limit_kmh": 60.0, "end_elevation_m": 4.5},
]


def stage_feasibility(route, vehicle, cfg, s, v_grid, k):
    """Transitions v_i -> v_j of stage k allowed by the comfort, brake and traction limits (numpy, from the
    vehicle dynamics module)."""
    ds = s[k + 1] - s[k]
    grade = route.grade_rad(0.5 * (s[k] + s[k + 1]))
    vi, vj = v_grid[:, None], v_grid[None, :]
    a = (vj**2 - vi**2) / (2 * ds)
    vh = np.maximum(vi, vj)
    ok = (a <= cfg.comfort_accel_mps2 + 1e-9) & (
        a >= -min(cfg.comfort_decel_mps2, vehicle.max_brake_decel_mps2) - 1e-9
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        ok &= tractive_force_n(vehicle, vh, a, grade) <= max_tractive_force_n(vehicle, vh)
    ok &= (vi + vj) > 0
    return ok, a, grade, ds


def node_allowed(route, s, v_grid, stops, v_start, v_end):
    lim = route.speed_limit_between_mps(s, s)
    allowed = v_grid[None, :] <= lim[:, None] + 1e-9
    for p in stops:
        allowed[np.argmin(np.abs(s - p)), 1:] = False
    allowed[0] = np.isclose(v_grid, v_start)
    allowed[-1] = np.isclose(v_grid, v_end)
    return allowed


def brute_force_cost(route, vehicle, fuel, cfg, s, v_grid, stops, w, v_start=0.0, v_end=0.0):
    """Backward recursion over full nv x nv matrices, costs from the fuel model's numpy API."""
    allowed = node_allowed(route, s, v_grid, stops, v_start, v_end)
    J = np.where(allowed[-1], 0.0, np.inf)
    vi, vj = v_grid[:, None], v_grid[None, :]
    for k in range(len(s) - 2, -1, -1):
        ok, a, grade, ds = stage_feasibility(route, vehicle, cfg, s, v_grid, k)
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = 2 * ds / (vi + vj)
            rate = fuel.rate_g_s(np.broadcast_to(0.5 * (vi + vj), a.shape), a, grade)
            C = np.where(ok, (rate + w) * dt, np.inf) + J[None, :]
        J = np.where(allowed[k], C.min(axis=1), np.inf)
    return float(J[np.isclose(v_grid, v_start)][0])


@pytest.mark.parametrize(
    ("fuel_name", "weak", "w"), [("paper", False, 0.25), ("paper", True, 2.0), ("willans", False, 0.8)]
)
def test_kernel_matches_brute_force_recursion(route_factory, car, fuel_name, weak, w):
    vehicle = car.replace(max_power_w=30_000.0, max_tractive_force_n=2_400.0) if weak else car
    fuel = get_fuel_model(fuel_name, vehicle)
    route = route_factory(TINY_SEGMENTS, stops=[60.0])
    cfg = DPConfig(ds_m=5.0, dv_mps=0.5, time_weight_g_per_s=w)
    problem = build_problem(route, vehicle, fuel, cfg)
    prof = problem.solve()
    expected = brute_force_cost(
        route, vehicle, fuel, cfg, problem.s_m, problem.dp_problem.v_grid_mps, [60.0], w
    )
    assert prof.cost == pytest.approx(expected, rel=1e-9)


def test_profile_reports_the_optimised_cost(arlington, car, paper, fuel_of):
    problem = build_problem(arlington, car, paper, DPConfig())
    prof, sol = problem.solve_with_stats()
    assert prof.cost == pytest.approx(sol.cost, rel=1e-10)
    assert prof.fuel_g == pytest.approx(fuel_of(prof, arlington, paper), rel=1e-10)
    assert prof.fuel_cum_g[-1] == prof.fuel_g and np.all(np.diff(prof.fuel_cum_g) > 0)


@pytest.mark.parametrize("stop_at_signals", [True, False])
@pytest.mark.parametrize("fuel_name", ["paper", "willans"])
def test_dp_costs_no_more_than_driving_at_the_limit(arlington, car, stop_at_signals, fuel_name):
    fuel = get_fuel_model(fuel_name, car)
    cfg = DPConfig()
    eco = solve_eco_cruise(arlington, car, fuel, cfg, stop_at_signals=stop_at_signals)
    ref = drive_at_limit_reference(arlington, car, fuel, cfg, stop_at_signals=stop_at_signals)
    assert ref.stop_positions_m == eco.stop_positions_m
    assert eco.cost <= ref.cost
    assert eco.fuel_g < ref.fuel_g  # and it saves fuel, not only time-weighted cost


def test_dp_beats_the_reference_with_a_weak_car_on_hills(route_factory, car):
    weak = car.replace(max_power_w=40_000.0)
    route = route_factory(
        [
            {"length_m": 400.0, "speed_limit_kmh": 70.0, "end_elevation_m": 24.0},
            {"length_m": 400.0, "speed_limit_kmh": 50.0, "end_elevation_m": 4.0},
            {"length_m": 400.0, "speed_limit_kmh": 70.0, "end_elevation_m": 10.0},
        ],
        stops=[800.0],
    )
    fuel = get_fuel_model("paper", weak)
    eco = solve_eco_cruise(route, weak, fuel)
    ref = drive_at_limit_reference(route, weak, fuel)
    assert eco.cost <= ref.cost


def flat_minimiser_mps(fuel, w):
    """argmin over v of (rate(v, a=0, flat) + w) / v, on a 1 mm/s scan."""
    v = np.arange(1.0, 30.0, 1e-3)
    return float(v[np.argmin((fuel.rate_g_s(v, 0.0, 0.0) + w) / v)])


@pytest.mark.parametrize("w", [0.25, 0.8])
def test_flat_cruise_speed_is_the_analytic_minimiser(route_factory, car, paper, w):
    """Paper model on a 50 km flat road: mid-route, the DP cruises at argmin (rate + w) / v within one grid
    step.

    The road is long so that the kinetic energy spent pulling away (and lost at the final stop), which pulls
    the cruise speed of a short trip below the minimiser, is negligible. (With the Willans model the fuel map
    is not convex in power and the DP prefers pulse-and-glide, so only the paper model has a steady
    optimum.)"""
    route = route_factory([{"length_m": 50_000.0, "speed_limit_kmh": 100.0}])
    cfg = DPConfig(ds_m=10.0, dv_mps=0.1, time_weight_g_per_s=w)
    prof = solve_eco_cruise(route, car, paper, cfg)
    vp = car
    aero = 0.5 * vp.air_density_kg_m3 * vp.frontal_area_m2 * vp.drag_coefficient
    eta_e_lhv = vp.engine_efficiency * vp.fuel_lhv_j_per_g
    # d/dv [(A v^2 + R) / eta_t + (P_acc + w eta_e LHV) / v] = 0
    analytic = (vp.transmission_efficiency * (vp.accessory_power_w + w * eta_e_lhv) / (2 * aero)) ** (1 / 3)
    assert flat_minimiser_mps(paper, w) == pytest.approx(analytic, abs=2e-3)
    middle = (prof.s_m > 24_000) & (prof.s_m < 26_000)
    assert np.all(np.abs(prof.v_mps[middle] - analytic) <= cfg.dv_mps)


def test_halving_the_grid_changes_the_cost_by_less_than_half_a_percent(route_factory, car, paper):
    route = route_factory(
        [
            {"length_m": 300.0, "speed_limit_kmh": 50.0},
            {"length_m": 300.0, "speed_limit_kmh": 70.0, "end_elevation_m": 12.0},
            {"length_m": 200.0, "speed_limit_kmh": 50.0, "end_elevation_m": 6.0},
        ],
        stops=[300.0],
    )
    coarse = solve_eco_cruise(route, car, paper, DPConfig(ds_m=2.0, dv_mps=0.1))
    fine = solve_eco_cruise(route, car, paper, DPConfig(ds_m=1.0, dv_mps=0.05))
    assert abs(coarse.cost - fine.cost) / fine.cost < 0.005
    assert abs(coarse.fuel_g - fine.fuel_g) / fine.fuel_g < 0.01


HYPO_SEGMENTS = [
    {"length_m": 100.0, "speed_limit_kmh": 40.0},
    {"length_m": 100.0, "speed_limit_kmh": 60.0, "end_elevation_m": 5.0},
    {"length_m": 100.0, "speed_limit_kmh": 50.0, "end_elevation_m": 1.0},
]


@pytest.fixture(scope="module")
def hypo_case(route_factory, car, paper):
    route = route_factory(HYPO_SEGMENTS, stops=[150.0])
    cfg = DPConfig(ds_m=5.0, dv_mps=0.5, time_weight_g_per_s=0.5)
    problem = build_problem(route, car, paper, cfg)
    s, v_grid = problem.s_m, problem.dp_problem.v_grid_mps
    allowed = node_allowed(route, s, v_grid, [150.0], 0.0, 0.0)
    feas = [stage_feasibility(route, car, cfg, s, v_grid, k)[0] for k in range(len(s) - 1)]
    best = problem.solve()
    best_idx = np.array([int(np.argmin(np.abs(v_grid - x))) for x in best.v_mps])
    return problem, v_grid, allowed, feas, best, best_idx


def random_walk(data, allowed, feas, k0, i0, k1, targets):
    """Grid indices of nodes k0..k1 of a random admissible path from index i0 at node k0 that ends in
    ``targets`` (a boolean mask) at node k1: nodes that cannot reach the target are never entered."""
    alive = {k1: allowed[k1] & targets}
    for k in range(k1 - 1, k0 - 1, -1):
        alive[k] = allowed[k] & (feas[k] & alive[k + 1][None, :]).any(axis=1)
    assert alive[k0][i0]
    idx = [i0]
    for k in range(k0, k1):
        options = np.flatnonzero(feas[k][idx[-1]] & alive[k + 1])
        # Lean towards the fastest option now and then, so faster profiles are drawn too.
        pick = data.draw(st.integers(0, len(options) - 1) | st.just(len(options) - 1))
        idx.append(int(options[pick]))
    return idx


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_feasible_profiles_never_beat_the_dp(hypo_case, data):
    problem, v_grid, allowed, feas, best, _ = hypo_case
    n = len(feas)
    idx = random_walk(data, allowed, feas, 0, int(np.flatnonzero(allowed[0])[0]), n, allowed[n])
    v = v_grid[idx]
    assert problem.violations(v) == []
    assert problem.evaluate(v).cost >= best.cost * (1 - 1e-12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), k0=st.integers(0, 59), length=st.integers(1, 15))
def test_random_detours_from_the_optimum_never_beat_it(hypo_case, data, k0, length):
    """Near-optimal competitors: the DP's path with a random feasible detour between two of its nodes."""
    problem, v_grid, allowed, feas, best, best_idx = hypo_case
    k1 = min(k0 + length, len(feas))
    target = np.zeros(len(v_grid), dtype=bool)
    target[best_idx[k1]] = True
    detour = random_walk(data, allowed, feas, k0, int(best_idx[k0]), k1, target)
    idx = np.concatenate([best_idx[:k0], detour, best_idx[k1 + 1 :]])
    v = v_grid[idx]
    assert problem.violations(v) == []
    assert problem.evaluate(v).cost >= best.cost * (1 - 1e-12)
