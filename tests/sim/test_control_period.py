"""``[controller] control_period_s``: the controller runs every k simulation steps and its command is held between."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ecodrive.cases import get_case
from ecodrive.errors import ScenarioError
from ecodrive.scenario import Scenario, control_steps, load_scenario, scenario_from_dict
from ecodrive.sim.runner import RunResult, controller_params, run_case
from ecodrive.vehicle.params import vehicle_from_spec


def _with_period(period_s: Any) -> Scenario:
    data = load_scenario("arlington").model_dump(mode="python")
    data.pop("source", None)
    data["controller"]["control_period_s"] = period_s
    return scenario_from_dict(data, "<arlington with a control period>")


@pytest.fixture(scope="module")
def runs() -> dict[float, RunResult]:
    base = load_scenario("arlington")
    return {
        0.1: run_case(base, get_case("v2i"), backend="kinematic"),
        0.2: run_case(_with_period(0.2), get_case("v2i"), backend="kinematic"),
    }


def test_the_default_period_is_one_simulation_step() -> None:
    sc = load_scenario("arlington")
    assert sc.controller.control_period_s == 0.1
    assert control_steps(sc.controller.control_period_s, 0.1) == 1
    vehicle = vehicle_from_spec(sc.vehicle.preset, {})
    assert controller_params(_with_period(0.3), vehicle, 0.1).control_period_s == 0.3


def test_the_default_period_leaves_the_fingerprint_alone() -> None:
    assert _with_period(0.1).fingerprint() == load_scenario("arlington").fingerprint()
    assert _with_period(0.2).fingerprint() != load_scenario("arlington").fingerprint()


def test_a_slower_controller_holds_its_command_between_its_steps(runs: dict[float, RunResult]) -> None:
    slow = runs[0.2]
    assert slow.summary["red_light_violations"] == 0
    assert slow.summary["stop_sign_violations"] == 0
    assert slow.summary["collisions"] == 0
    df = slow.trace.to_pandas()
    # the trace keeps one row per 0.1 s simulation step
    assert np.allclose(np.diff(df["t_s"].to_numpy()), 0.1)
    a = df["a_mps2"].to_numpy()
    held = np.arange(1, len(a)) % 2 == 1  # rows 1, 3, 5... are the steps between two controller calls
    changed = a[1:] != a[:-1]
    assert not np.any(changed & held), "the acceleration changed on a step where the controller holds"
    assert np.count_nonzero(changed) > 100  # it does change on the controller's own steps
    # the 0.1 s controller changes its command on consecutive steps
    fast = runs[0.1].trace.to_pandas()["a_mps2"].to_numpy()
    assert np.any((fast[1:] != fast[:-1]) & (np.arange(1, len(fast)) % 2 == 1))


def test_a_slower_controller_burns_about_the_same_fuel(runs: dict[float, RunResult]) -> None:
    assert runs[0.2].summary["fuel_g"] == pytest.approx(runs[0.1].summary["fuel_g"], rel=0.03)
    assert runs[0.2].summary["travel_time_s"] == pytest.approx(runs[0.1].summary["travel_time_s"], rel=0.03)


@pytest.mark.parametrize("period", [0.15, 0.0, -1.0, 0.05, float("inf"), float("nan")])
def test_a_period_that_is_not_a_whole_number_of_steps_is_refused_on_one_line(period: float) -> None:
    with pytest.raises(ScenarioError) as err:
        _with_period(period)
    message = str(err.value)
    assert "controller.control_period_s" in message
    assert "\n" not in message


@pytest.mark.parametrize(
    ("period", "steps"), [(0.1, 1), (0.2, 2), (0.3, 3), (1.0, 10), (0.15, None), (0.0, None)]
)
def test_control_steps(period: float, steps: int | None) -> None:
    assert control_steps(period, 0.1) == steps


def test_the_lead_broadcasts_every_simulation_step_whatever_the_control_period() -> None:
    """Between two control steps the observation is not built, but the lead's V2V messages still go onto the
    channel every 0.1 s: the controller receives a message at most one step (plus latency) old."""
    from ecodrive.control.types import ControllerParams
    from ecodrive.route import Route
    from ecodrive.scenario import load_scenario
    from ecodrive.sim.backend import EgoView, OtherVehicle
    from ecodrive.sim.observe import ObservationBuilder

    route = Route.from_scenario(load_scenario("arlington"))
    obs_builder = ObservationBuilder(route, ControllerParams(control_period_s=0.3), seed=1)
    lead = OtherVehicle("lead", 30.0, 15.0, 0.5, True)
    for k in range(6):
        view = EgoView(t_s=10.0 + 0.1 * k, entered=True, arrived=False, s_m=100.0, speed_mps=15.0, lead=lead)
        if k % 3 == 0:
            obs = obs_builder.build(view)
        else:
            obs_builder.broadcast(view)
    assert obs_builder.channel.sent_count == 6
    assert obs.lead is not None and obs.lead.v2v_age_s == pytest.approx(0.1)
