"""What every registered mode promises, whatever it observes: one protocol (``reset`` and ``decide`` returning a
:class:`Decision`), a finite acceleration within the vehicle's limits, the same answer after a reset, and no state
shared with another instance. Runs over every name in the registry, so a new mode is checked the day it is
registered."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecodrive.control.modes.registry import MODES, ModeDeps, ModeSettings, build_mode
from ecodrive.control.types import (
    ControllerParams,
    Decision,
    LeadVehicle,
    LeadVerdict,
    ModeContext,
    Neighbour,
    Observation,
    SignalProgram,
    SpatMessage,
    StopSignAhead,
)
from ecodrive.vehicle.fuel import get_fuel_model
from ecodrive.vehicle.params import VehicleParams

PARAMS = ControllerParams()
CAR = VehicleParams()


class _Reference:
    """A constant Eco-Cruise reference."""

    def __init__(self, speed_mps: float) -> None:
        self.speed_mps = speed_mps

    def speed_at(self, s_m: float) -> float:
        return self.speed_mps

    def accel_at(self, s_m: float) -> float:
        return 0.0


def _deps() -> ModeDeps:
    return ModeDeps(PARAMS, CAR, _Reference(13.0), get_fuel_model("paper", CAR), ModeSettings())


@st.composite
def situations(draw: st.DrawFn) -> tuple[Observation, ModeContext]:
    t = draw(st.floats(0.0, 500.0))
    v = draw(st.floats(0.0, 25.0))
    spat: tuple[SpatMessage, ...] = ()
    if draw(st.booleans()):
        green, red = draw(st.floats(10.0, 60.0)), draw(st.floats(10.0, 60.0))
        prog = SignalProgram(green + 4.0 + red, green, 4.0, draw(st.floats(0.0, 100.0)))
        end = t + draw(st.floats(0.0, 60.0))
        state = draw(st.sampled_from(["G", "Y", "R"]))
        program = prog if draw(st.booleans()) else None
        spat = (SpatMessage("tl", draw(st.floats(0.05, 300.0)), state, end, end, program, t),)
    lead = None
    if draw(st.booleans()):
        accel = draw(st.one_of(st.none(), st.floats(-4.0, 3.0)))
        lead = LeadVehicle("lead", draw(st.floats(0.5, 150.0)), draw(st.floats(0.0, 25.0)), accel, 0.1)
    left = (
        Neighbour("l", draw(st.floats(1.0, 80.0)), draw(st.floats(0.0, 25.0)))
        if draw(st.booleans())
        else None
    )
    obs = Observation(
        t_s=t,
        s_m=draw(st.floats(0.0, 5000.0)),
        speed_mps=v,
        accel_mps2=draw(st.floats(-3.0, 2.0)),
        lane_index=0,
        n_lanes=2,
        speed_limit_mps=draw(st.floats(8.0, 25.0)),
        lead=lead,
        spat=spat,
        next_stop_sign=StopSignAhead("stop", draw(st.floats(0.0, 400.0))) if draw(st.booleans()) else None,
        left_leader=left,
        lane_change_allowed_left=True,
    )
    ctx = ModeContext(
        horizon_m=draw(st.one_of(st.none(), st.floats(0.01, 500.0))),
        reference_speed_mps=draw(st.floats(0.0, 25.0)),
        lead_verdict=draw(st.sampled_from(list(LeadVerdict))),
    )
    return obs, ctx


@pytest.mark.parametrize("name", list(MODES))
@settings(max_examples=60, derandomize=True, deadline=None)
@given(situation=situations())
def test_every_registered_mode_keeps_the_contract(
    name: str, situation: tuple[Observation, ModeContext]
) -> None:
    obs, ctx = situation
    mode = build_mode(name, _deps())
    assert type(mode).name == name and mode.name == name
    d = mode.decide(obs, ctx)
    assert isinstance(d, Decision)
    assert math.isfinite(d.accel_mps2), name
    assert -PARAMS.max_brake_decel_mps2 - 1e-9 <= d.accel_mps2 <= PARAMS.comfort_accel_mps2 + 1e-9, name
    assert math.isnan(d.speed_mps) or d.speed_mps >= 0.0, name
    assert d.lane_change in (-1, 0, 1) and (d.lane_change == 0 or d.applies), name
    assert isinstance(d.reason, str) and d.reason, name
    mode.reset()
    assert mode.decide(obs, ctx) == d, f"{name} depends on state left from before reset()"


@pytest.mark.parametrize("name", list(MODES))
@settings(max_examples=20, derandomize=True, deadline=None)
@given(first=situations(), others=st.lists(situations(), min_size=5, max_size=30))
def test_two_instances_share_nothing(
    name: str, first: tuple[Observation, ModeContext], others: list[tuple[Observation, ModeContext]]
) -> None:
    """Driving one instance through many situations does not change what a second instance decides."""
    deps = _deps()
    a, b = build_mode(name, deps), build_mode(name, deps)
    alone = b.decide(*first)
    b.reset()
    for obs, ctx in others:
        a.decide(obs, ctx)
    assert b.decide(*first) == alone


def test_unknown_mode_name_is_refused_with_a_hint() -> None:
    with pytest.raises(ValueError, match="did you mean 'eco-cacc'"):
        build_mode("eco-cac", _deps())
