"""What every V2I mode promises, whatever it observes: a finite recommendation within the limits, the same answer
after a reset, and documented parameters."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecodrive.control.modes import eco_approach, eco_departure, eco_stop, pass_at_green, profiles, transition
from ecodrive.control.modes.eco_approach import EcoApproach
from ecodrive.control.modes.eco_departure import EcoDeparture
from ecodrive.control.modes.eco_stop import EcoStop
from ecodrive.control.modes.pass_at_green import PassAtGreen
from ecodrive.control.types import ControllerParams, SignalProgram, SpatMessage, StopSignAhead
from ecodrive.vehicle.params import VehicleParams

from .harness import ConstantReference, observation

PARAMS = ControllerParams()
CAR = VehicleParams()
MODULES = [transition, profiles, pass_at_green, eco_approach, eco_departure, eco_stop]


def _modes() -> list:
    ref = ConstantReference(13.0)
    return [
        PassAtGreen(PARAMS, CAR, ref),
        EcoApproach(PARAMS, CAR),
        EcoDeparture(PARAMS, CAR, ref),
        EcoStop(PARAMS, CAR),
    ]


@st.composite
def observations(draw: st.DrawFn):  # type: ignore[no-untyped-def]
    t = draw(st.floats(0.0, 500.0))
    v = draw(st.floats(0.0, 25.0))
    a = draw(st.floats(-3.0, 2.0))
    spat = ()
    if draw(st.booleans()):
        green = draw(st.floats(10.0, 60.0))
        red = draw(st.floats(10.0, 60.0))
        prog = SignalProgram(green + 4.0 + red, green, 4.0, draw(st.floats(0.0, 100.0)))
        end = t + draw(st.floats(0.0, 60.0))
        state = draw(st.sampled_from(["G", "Y", "R"]))
        with_prog = draw(st.booleans())
        spat = (
            SpatMessage("tl", draw(st.floats(0.05, 300.0)), state, end, end, prog if with_prog else None, t),
        )
    sign = StopSignAhead("stop", draw(st.floats(0.0, 400.0))) if draw(st.booleans()) else None
    return observation(t, draw(st.floats(0.0, 5000.0)), v, a, draw(st.floats(8.0, 25.0)), spat, sign)


@settings(max_examples=80, derandomize=True, deadline=None)
@given(obs=observations())
def test_every_mode_gives_a_finite_bounded_repeatable_recommendation(obs) -> None:  # type: ignore[no-untyped-def]
    for mode in _modes():
        assert isinstance(mode.name, str) and mode.name
        rec = mode.decide(obs)
        assert math.isfinite(rec.speed_mps) and math.isfinite(rec.accel_mps2), mode.name
        assert rec.speed_mps >= 0.0, mode.name
        assert -PARAMS.max_brake_decel_mps2 - 1e-9 <= rec.accel_mps2 <= PARAMS.comfort_accel_mps2 + 1e-9, (
            mode.name
        )
        assert isinstance(rec.reason, str) and rec.reason, mode.name
        mode.reset()
        again = mode.decide(obs)
        assert again == rec, f"{mode.name} depends on state left from before reset()"


def _dataclasses() -> list[type]:
    out = []
    for module in MODULES:
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if dataclasses.is_dataclass(obj) and obj.__module__ == module.__name__:
                out.append(obj)
    return out


def _is_docstring(node: ast.AST | None) -> bool:
    return (
        isinstance(node, ast.Expr)
        and isinstance(node.value, ast.Constant)
        and isinstance(node.value.value, str)
    )


@pytest.mark.parametrize("cls", _dataclasses(), ids=lambda c: c.__name__)
def test_every_field_has_a_docstring(cls: type) -> None:
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body  # type: ignore[attr-defined]
    documented = {
        node.target.id
        for node, nxt in zip(body, [*body[1:], None], strict=True)
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and _is_docstring(nxt)
    }
    fields = {f.name for f in dataclasses.fields(cls)}
    assert fields <= documented, f"undocumented: {sorted(fields - documented)}"


@pytest.mark.parametrize(
    "cls", [c for c in _dataclasses() if c.__name__.endswith("Params")], ids=lambda c: c.__name__
)
def test_parameter_sets_are_frozen(cls: type) -> None:
    obj = cls()
    field = dataclasses.fields(cls)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, field, 0.0)
