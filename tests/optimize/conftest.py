"""Shared helpers of the optimiser tests: small routes, the vehicle, the fuel models and an independent
constraint check."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest

from ecodrive.optimize import DPConfig, SpeedProfile
from ecodrive.route import Route
from ecodrive.scenario import load_scenario, scenario_from_dict
from ecodrive.vehicle.dynamics import max_tractive_force_n, tractive_force_n
from ecodrive.vehicle.fuel import FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams, get_preset

RouteFactory = Callable[..., Route]


def make_route(
    segments: Sequence[dict[str, Any]],
    stops: Sequence[float] = (),
    signals: Sequence[float] = (),
    start_elevation_m: float = 0.0,
) -> Route:
    """A route from segment tables; signals get a 60 s cycle (the DP ignores their timing)."""
    data = {
        "name": "test",
        "route": {
            "lanes_per_direction": 1,
            "start_elevation_m": start_elevation_m,
            "segments": list(segments),
            "stop_signs": [{"position_m": p} for p in stops],
            "signals": [
                {"position_m": p, "cycle_s": 60.0, "green_s": 30.0, "yellow_s": 3.0} for p in signals
            ],
        },
    }
    return Route.from_scenario(scenario_from_dict(data))


@pytest.fixture(scope="session")
def car() -> VehicleParams:
    return get_preset("midsize_sedan")


@pytest.fixture(scope="session")
def paper(car: VehicleParams) -> FuelModel:
    return get_fuel_model("paper", car)


@pytest.fixture(scope="session")
def arlington() -> Route:
    return Route.from_scenario(load_scenario("arlington"))


def assert_feasible(
    profile: SpeedProfile,
    route: Route,
    vehicle: VehicleParams,
    cfg: DPConfig,
    stops: Sequence[float],
    v_start_mps: float = 0.0,
    v_end_mps: float = 0.0,
) -> None:
    """Every constraint of the Eco-Cruise problem, checked with the Route and vehicle dynamics (not the
    solver)."""
    s, v = profile.s_m, profile.v_mps
    assert v[0] == pytest.approx(v_start_mps, abs=1e-12)
    assert v[-1] == pytest.approx(v_end_mps, abs=1e-12)
    # Speed limit at every node (the lower one on a boundary) and inside every stage.
    assert np.all(v <= route.speed_limit_between_mps(s, s) + 1e-9)
    mid = 0.5 * (s[:-1] + s[1:])
    for frac in (0.01, 0.5, 0.99):
        x = s[:-1] + frac * np.diff(s)
        assert np.all(profile.speed_at(x) <= route.speed_limit_mps(x) + 1e-9)
    # Comfort limits and the brake limit on each stage's constant acceleration.
    a = (v[1:] ** 2 - v[:-1] ** 2) / (2 * np.diff(s))
    np.testing.assert_allclose(profile.a_mps2[:-1], a, atol=1e-9)
    assert a.max() <= cfg.comfort_accel_mps2 + 1e-9
    assert a.min() >= -min(cfg.comfort_decel_mps2, vehicle.max_brake_decel_mps2) - 1e-9
    # Traction limit (eq. 10) at the stage's highest speed, where the margin is smallest.
    vh = np.maximum(v[:-1], v[1:])
    need = tractive_force_n(vehicle, vh, a, route.grade_rad(mid))
    assert np.all(need <= max_tractive_force_n(vehicle, vh) + 1e-6)
    # Mandatory stops: a node at each, speed 0 there.
    for p in stops:
        assert np.min(np.abs(s - p)) < 1e-9
        assert profile.speed_at(p) == 0.0
    assert profile.stop_positions_m == pytest.approx(tuple(stops))
    # Times follow from constant acceleration.
    np.testing.assert_allclose(np.diff(profile.t_s), 2 * np.diff(s) / (v[:-1] + v[1:]), rtol=1e-12)


def independent_fuel_g(profile: SpeedProfile, route: Route, fuel: FuelModel) -> float:
    """Fuel of a profile from the fuel model's numpy API: rate at each stage's mean speed x duration."""
    s, v = profile.s_m, profile.v_mps
    a = (v[1:] ** 2 - v[:-1] ** 2) / (2 * np.diff(s))
    dt = 2 * np.diff(s) / (v[:-1] + v[1:])
    rate = fuel.rate_g_s(0.5 * (v[:-1] + v[1:]), a, route.grade_rad(0.5 * (s[:-1] + s[1:])))
    return float(np.sum(rate * dt))


@pytest.fixture(scope="session")
def route_factory() -> RouteFactory:
    """:func:`make_route` (test modules take it as a fixture so no module imports another's conftest)."""
    return make_route


@pytest.fixture(scope="session")
def check_feasible() -> Callable[..., None]:
    """:func:`assert_feasible`."""
    return assert_feasible


@pytest.fixture(scope="session")
def fuel_of() -> Callable[[SpeedProfile, Route, FuelModel], float]:
    """:func:`independent_fuel_g`."""
    return independent_fuel_g
