"""The controller's rooms read nothing of a mode but its Decision: every mode is wrapped in a proxy that offers
only the protocol (``name``, ``reset``, ``decide``) and raises on anything else, and whole closed-loop runs still
complete and decide exactly as with the bare modes."""

from __future__ import annotations

from typing import Any

import pytest

import ecodrive.control.controller as controller_module
from ecodrive.cases import get_case
from ecodrive.control.modes.registry import build_mode
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case
from ecodrive.sim.v2x import SpatFaults
from tests.control.test_v2i_state_machine import long_red


class StrictMode:
    """A mode seen only through its protocol."""

    def __init__(self, mode: Any) -> None:
        object.__setattr__(self, "_mode", mode)
        object.__setattr__(self, "name", mode.name)

    def reset(self) -> None:
        self._mode.reset()

    def decide(self, obs: Any, *args: Any) -> Any:
        return self._mode.decide(obs, *args)

    def __getattr__(self, attr: str) -> Any:
        raise AssertionError(f"a room read {attr!r} of mode {self.name!r}: only its Decision may be read")


def _strict(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(
        controller_module, "build_mode", lambda name, deps: StrictMode(build_mode(name, deps))
    )


KINEMATIC = [
    ("arlington", "eco-cruise", None),
    ("arlington", "v2i", None),
    ("arlington", "v2i", SpatFaults(time_shift_s=3.0)),
    ("arlington", "v2i", SpatFaults(staleness_s=2.0)),
    ("long_red", "v2i", None),
]


@pytest.mark.parametrize(("scenario", "case", "faults"), KINEMATIC)
def test_kinematic_runs_through_the_protocol_only(
    scenario: str, case: str, faults: SpatFaults | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    sc = load_scenario("arlington") if scenario == "arlington" else long_red()
    bare = run_case(sc, get_case(case), backend="kinematic", spat_faults=faults).summary
    _strict(monkeypatch)
    strict = run_case(sc, get_case(case), backend="kinematic", spat_faults=faults).summary
    assert strict == bare


@pytest.mark.sumo
@pytest.mark.parametrize("case", ["eco-cacc-lc", "cacc"])
def test_traffic_runs_through_the_protocol_only(case: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Car following, the leader monitor and Lane Change with traffic (seed 43 changes lanes)."""
    _strict(monkeypatch)
    s = run_case(load_scenario("arlington"), get_case(case), backend="sumo", seed=43).summary
    assert s["collisions"] == 0
    assert s["mode_time_s"].get("cacc", 0.0) + s["mode_time_s"].get("acc", 0.0) > 0.0
    if case == "eco-cacc-lc":
        assert s["lane_changes"] > 0
