"""Controllers are per vehicle: built from their own Route, vehicle, fuel model and parameters; two in one process
share nothing (side by side on different routes, each decides exactly as it does alone); the scenario's fuel model
reaches every mode that prices fuel; a Route can be built from plain arrays."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterator

import numpy as np
import pytest

from ecodrive.cases import get_case
from ecodrive.control.types import Command, Observation, SpatMessage
from ecodrive.route import Route, Signal, StopSign
from ecodrive.scenario import Scenario, load_scenario
from ecodrive.sim.backend import EgoControl, RunSpec
from ecodrive.sim.kinematic import KinematicBackend
from ecodrive.sim.observe import ObservationBuilder
from ecodrive.sim.runner import build_controller, controller_params
from ecodrive.vehicle import dynamics
from ecodrive.vehicle.params import vehicle_from_spec
from tests.control.test_supervisor_v2i import corridor


def _with_fuel_model(sc: Scenario, name: str) -> Scenario:
    return sc.model_copy(update={"controller": sc.controller.model_copy(update={"fuel_model": name})})


def drive(sc: Scenario, case: str) -> Iterator[Command]:
    """One controller in closed loop on the kinematic backend, one command per step."""
    route = Route.from_scenario(sc)
    vehicle = vehicle_from_spec(sc.vehicle.preset, dict(sc.vehicle.model_extra or {}))
    params = controller_params(sc, vehicle, 0.1)
    backend = KinematicBackend()
    backend.start(RunSpec(scenario=sc, route=route, vehicle=vehicle, seed=42, with_traffic=False))
    observer = ObservationBuilder(route, params, seed=42)
    controller = None
    try:
        while True:
            view = backend.read()
            if view.arrived or (view.s_m >= route.length_m - 1.0 and view.speed_mps < 0.1) or view.t_s > 1500:
                return
            if not view.entered:
                backend.advance()
                continue
            if controller is None:
                controller = build_controller(get_case(case), sc, route, vehicle, params, s_start_m=view.s_m)
            cmd = controller.step(observer.build(view))
            grade = route.grade_at(view.s_m)
            _, v_new, a = dynamics.step(vehicle, view.s_m, view.speed_mps, cmd.accel_mps2, grade, 0.1)
            backend.apply(EgoControl(v_new, a, cmd.lane_change, cmd.cross_junction))
            backend.advance()
            yield cmd
    finally:
        backend.close()


def _plain(commands: list[Command]) -> list[str]:
    return [repr(dataclasses.astuple(c)) for c in commands]


def test_two_controllers_side_by_side_decide_as_they_do_alone() -> None:
    a_sc, b_sc = load_scenario("arlington"), corridor(20.0, (5.0, 30.0, 12.0))
    alone_a, alone_b = _plain(list(drive(a_sc, "v2i"))), _plain(list(drive(b_sc, "v2i")))
    together_a: list[Command] = []
    together_b: list[Command] = []
    for ca, cb in itertools.zip_longest(drive(a_sc, "v2i"), drive(b_sc, "v2i")):
        if ca is not None:
            together_a.append(ca)
        if cb is not None:
            together_b.append(cb)
    assert len(alone_a) > 3000 and len(alone_b) > 1000
    assert _plain(together_a) == alone_a
    assert _plain(together_b) == alone_b


@pytest.mark.parametrize("fuel_model", ["paper", "willans"])
def test_the_scenarios_fuel_model_reaches_every_mode_that_prices_fuel(fuel_model: str) -> None:
    sc = _with_fuel_model(load_scenario("arlington"), fuel_model)
    route = Route.from_scenario(sc)
    vehicle = vehicle_from_spec(sc.vehicle.preset, {})
    ctrl = build_controller(get_case("v2i"), sc, route, vehicle, controller_params(sc, vehicle, 0.1))
    assert ctrl.fuel_model.name == fuel_model
    for name in ("pass-at-green", "eco-departure", "eco-stop"):
        assert ctrl.modes[name].fuel_model.name == fuel_model, name  # type: ignore[attr-defined]


def test_pass_at_green_prices_its_plan_with_the_scenarios_model() -> None:
    """The same pass planned by two controllers differs only by fuel model: its fuel is the model's."""
    plans = {}
    for model in ("paper", "willans"):
        sc = _with_fuel_model(load_scenario("arlington"), model)
        route = Route.from_scenario(sc)
        vehicle = vehicle_from_spec(sc.vehicle.preset, {})
        ctrl = build_controller(get_case("v2i"), sc, route, vehicle, controller_params(sc, vehicle, 0.1))
        pag = ctrl.modes["pass-at-green"]
        msg = SpatMessage("s", 200.0, "G", 20.0, 20.0, None, 0.0)
        obs = Observation(0.0, 100.0, 15.0, 0.0, 0, 1, 20.0, spat=(msg,))
        assert pag.decide(obs).applies
        plans[model] = pag.plan  # type: ignore[attr-defined]
    assert plans["paper"] is not None and plans["willans"] is not None
    assert plans["paper"].fuel_g != pytest.approx(plans["willans"].fuel_g, rel=1e-3)


def test_route_from_arrays_is_the_route_from_segments() -> None:
    sc = load_scenario("arlington")
    a = Route.from_scenario(sc)
    lengths = a.segment_end_m - a.segment_start_m
    b = Route.from_arrays(
        "arlington",
        lengths,
        a.segment_speed_limit_mps,
        a.boundary_elevation_m,
        a.signals,
        a.stop_signs,
        a.lanes_per_direction,
    )
    for f in ("segment_start_m", "segment_end_m", "segment_speed_limit_mps", "boundary_elevation_m"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=0, atol=1e-9, err_msg=f)
    np.testing.assert_allclose(b.segment_grade_rad, a.segment_grade_rad, rtol=1e-12, atol=1e-15)
    assert b.signals == a.signals and b.stop_signs == a.stop_signs


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"segment_length_m": [], "speed_limit_mps": []}, "non-empty"),
        ({"segment_length_m": [100.0, -1.0], "speed_limit_mps": [10.0, 10.0]}, "positive"),
        ({"segment_length_m": [100.0], "speed_limit_mps": [10.0, 10.0]}, "one finite, positive limit"),
        ({"segment_length_m": [100.0], "speed_limit_mps": [10.0], "boundary_elevation_m": [0.0]}, "n \\+ 1"),
        (
            {
                "segment_length_m": [100.0],
                "speed_limit_mps": [10.0],
                "signals": (Signal("s", 150.0, 60, 30, 4, 0),),
            },
            "not on the route",
        ),
        (
            {"segment_length_m": [100.0], "speed_limit_mps": [10.0], "stop_signs": (StopSign("x", 0.0),)},
            "not on the route",
        ),
        (
            {"segment_length_m": [100.0], "speed_limit_mps": [10.0], "lanes_per_direction": 0},
            "lanes_per_direction",
        ),
    ],
)
def test_route_from_arrays_refuses_bad_arrays(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Route.from_arrays("r", **kw)
