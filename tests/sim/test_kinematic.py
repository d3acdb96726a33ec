"""The built-in kinematic backend: exact integration, signal truth from the scenario, clear misuse errors."""

from __future__ import annotations

import math

import pytest

from ecodrive.errors import SimulationError
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.backend import EgoControl, RunSpec
from ecodrive.sim.kinematic import KinematicBackend
from ecodrive.vehicle.params import get_preset


def _spec(**kw: object) -> RunSpec:
    sc = load_scenario("arlington")
    args: dict[str, object] = {"seed": 1, "with_traffic": False, **kw}
    return RunSpec(scenario=sc, route=Route.from_scenario(sc), vehicle=get_preset("midsize_sedan"), **args)  # type: ignore[arg-type]


def test_integrates_trapezoidal_and_reports_signal_truth() -> None:
    be = KinematicBackend()
    spec = _spec()
    be.start(spec)
    view = be.read()
    s0 = view.s_m
    assert s0 == pytest.approx(spec.vehicle.length_m + 0.1)  # rear just past the start, as SUMO places it
    assert view.entered and not view.arrived
    assert view.t_s == pytest.approx(spec.scenario.ego.depart_s + spec.step_length_s)
    # accelerate at 1 m/s^2 for 10 s: s = 50 m, v = 10 m/s
    for k in range(100):
        be.apply(EgoControl(speed_mps=(k + 1) * 0.1, accel_mps2=1.0))
        be.advance()
    view = be.read()
    assert view.speed_mps == pytest.approx(10.0)
    # 50 m along the slope, horizontally 50 cos(grade) (the first segment's grade is constant)
    grade = float(spec.route.grade_rad(s0))
    assert view.s_m == pytest.approx(s0 + 50.0 * math.cos(grade))
    assert view.accel_mps2 == pytest.approx(1.0)
    first = spec.route.signals[0]
    assert view.signals[0].signal_id == first.id
    assert view.signals[0].distance_m == pytest.approx(first.position_m - view.s_m)
    assert view.signals[0].state == first.state_at(view.t_s)
    assert view.signals[0].next_switch_s == pytest.approx(view.t_s + first.time_to_switch_s(view.t_s))


def test_refuses_traffic_and_sumo_driver() -> None:
    with pytest.raises(SimulationError, match="traffic"):
        KinematicBackend().start(_spec(with_traffic=True))
    with pytest.raises(SimulationError, match="sumo"):
        KinematicBackend().start(_spec(ego_driver="sumo"))
    be = KinematicBackend()
    be.start(_spec())
    with pytest.raises(SimulationError):
        be.apply(None)


def test_speed_never_negative_and_arrival() -> None:
    be = KinematicBackend()
    spec = _spec()
    be.start(spec)
    be.apply(EgoControl(speed_mps=-3.0, accel_mps2=-30.0))
    be.advance()
    assert be.read().speed_mps == 0.0
    v = 30.0
    while not be.read().arrived:
        be.apply(EgoControl(speed_mps=v, accel_mps2=0.0))
        be.advance()
    assert be.read().s_m >= spec.route.length_m
