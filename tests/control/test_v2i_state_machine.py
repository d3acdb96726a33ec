"""The V2I room's sequencing is an explicit state machine: its transition table, the refusal of any change not in
it, and the changes a closed-loop run actually makes."""

from __future__ import annotations

import pytest

from ecodrive.cases import get_case
from ecodrive.control.v2i import TRANSITIONS, RoadPhase
from ecodrive.route import Route
from ecodrive.scenario import Scenario, load_scenario, scenario_from_dict
from ecodrive.sim.runner import build_controller, controller_params
from ecodrive.vehicle.params import vehicle_from_spec
from tests.control.test_per_vehicle import drive
from tests.control.test_supervisor_v2i import corridor


def test_the_table_covers_every_phase_and_departures_end_in_cruise() -> None:
    assert set(TRANSITIONS) == set(RoadPhase)
    assert TRANSITIONS[RoadPhase.DEPARTURE] == {RoadPhase.CRUISE}
    assert TRANSITIONS[RoadPhase.DEPARTURE_DP] == {RoadPhase.CRUISE}
    for phase, targets in TRANSITIONS.items():
        assert phase not in targets, f"{phase} lists itself"
    # a Eco-Departure from a red light starts at the line the approach stopped at; the DP departure after the wait
    assert RoadPhase.DEPARTURE in TRANSITIONS[RoadPhase.APPROACH]
    assert RoadPhase.DEPARTURE_DP in TRANSITIONS[RoadPhase.ECO_STOP]
    # every phase can be reached from cruise, directly or through another phase
    reached, frontier = {RoadPhase.CRUISE}, [RoadPhase.CRUISE]
    while frontier:
        for nxt in TRANSITIONS[frontier.pop()]:
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    assert reached == set(RoadPhase)


def _controller():
    sc = load_scenario("arlington")
    route = Route.from_scenario(sc)
    vehicle = vehicle_from_spec(sc.vehicle.preset, {})
    return build_controller(get_case("v2i"), sc, route, vehicle, controller_params(sc, vehicle, 0.1))


def test_a_change_not_in_the_table_is_refused() -> None:
    room = _controller().v2i
    room.go(RoadPhase.APPROACH)
    room.go(RoadPhase.DEPARTURE)
    with pytest.raises(RuntimeError, match="departure -> pag is not a transition"):
        room.go(RoadPhase.PAG)
    assert room.phase is RoadPhase.DEPARTURE
    assert list(room.history) == [
        (RoadPhase.CRUISE, RoadPhase.APPROACH),
        (RoadPhase.APPROACH, RoadPhase.DEPARTURE),
    ]
    room.reset()
    assert room.phase is RoadPhase.CRUISE and list(room.history) == []


def long_red() -> Scenario:
    """A signal whose red the ego cannot avoid (5 s of green in 200 s, met after about 25 s), then a STOP sign."""
    data = {
        "name": "long_red",
        "route": {
            "lanes_per_direction": 1,
            "segments": [{"length_m": 900.0, "speed_limit_mph": 35}],
            "signals": [
                {"position_m": 300.0, "cycle_s": 200.0, "green_s": 5.0, "yellow_s": 4.0, "offset_s": 0.0}
            ],
            "stop_signs": [{"position_m": 650.0}],
        },
        "ego": {"depart_s": 0.0},
    }
    return scenario_from_dict(data, "long_red")


@pytest.mark.parametrize("scenario", ["arlington", "corridor", "long_red"])
def test_a_closed_loop_run_walks_the_table(scenario: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Driving a whole route, the room passes at green, approaches and departs from a red light, stops at the
    STOP sign and departs along the DP profile, and returns to cruise after each; every change is in the
    table (the room raises otherwise)."""
    import ecodrive.sim.runner as runner

    built = []
    original = runner.build_controller

    def spy(*args, **kw):  # type: ignore[no-untyped-def]
        ctrl = original(*args, **kw)
        built.append(ctrl)
        return ctrl

    monkeypatch.setattr("tests.control.test_per_vehicle.build_controller", spy)
    sc = {
        "arlington": lambda: load_scenario("arlington"),
        "corridor": lambda: corridor(20.0, (5.0, 30.0, 12.0)),
        "long_red": long_red,
    }[scenario]()
    modes = {cmd.mode for cmd in drive(sc, "v2i")}
    (ctrl,) = built
    seen = set(ctrl.v2i.history)
    assert (RoadPhase.ECO_STOP, RoadPhase.DEPARTURE_DP) in seen
    assert (RoadPhase.DEPARTURE_DP, RoadPhase.CRUISE) in seen
    assert {"eco-cruise", "eco-stop", "eco-departure"} <= modes
    if scenario == "long_red":
        assert (RoadPhase.CRUISE, RoadPhase.APPROACH) in seen
        assert (RoadPhase.APPROACH, RoadPhase.DEPARTURE) in seen
        assert (RoadPhase.DEPARTURE, RoadPhase.CRUISE) in seen
        assert "eco-approach" in modes
    else:
        assert (RoadPhase.CRUISE, RoadPhase.PAG) in seen and (RoadPhase.PAG, RoadPhase.CRUISE) in seen
        assert "pass-at-green" in modes
