"""The safety layer: overrides a mode that closes in too fast (reporting why), never otherwise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecodrive.control.safety import SafetyLayer, SafetyParams, max_safe_speed_mps, safe_gap_m
from ecodrive.control.types import Decision, LeadVehicle, Observation
from ecodrive.vehicle import dynamics

from .harness import CONTROLLER, DT_S, VEHICLE, Controlled, Scripted, observation, simulate


class Reckless:
    """A broken mode: always asks for +1.5 m/s^2, whatever is ahead."""

    name = "reckless"

    def reset(self) -> None:
        pass

    def decide(self, obs: Observation, ctx: object = None) -> Decision:
        return Decision(speed_mps=obs.speed_mps + 0.15, accel_mps2=1.5)

    def desired_gap_m(self, speed_mps: float) -> float:
        return 30.0


def _reckless_run(safety: bool) -> tuple[np.ndarray, list[str], np.ndarray]:
    lead = Scripted("lead", lambda t: -8.0 if t > 8.0 else 0.0, 15.0, s_m=60.0)
    run = simulate([lead], [Controlled("ego", Reckless(), 20.0, 0.0)], 20.0, safety=safety)
    ego = run["ego"]
    return ego.gap_m, ego.causes, ego.overridden


def test_overrides_a_mode_that_closes_too_fast_and_reports_the_cause() -> None:
    gap, causes, overridden = _reckless_run(safety=True)
    assert np.nanmin(gap) >= 1.99
    assert overridden.sum() > 10
    assert {c for c in causes if c} == {"gap_below_safe_distance"}
    # The same mode without the safety layer hits the lead: the test above can fail.
    gap_unsafe, _, _ = _reckless_run(safety=False)
    assert np.nanmin(gap_unsafe) < 0.0


def test_no_intervention_in_steady_following() -> None:
    layer = SafetyLayer(CONTROLLER, VEHICLE)
    for speed in (5.0, 13.4, 20.0, 30.0):
        for time_gap in (0.6, 0.9, 1.5):
            obs = observation(speed_mps=speed, lead=LeadVehicle("lead", 3.0 + time_gap * speed, speed, 0.0))
            for proposal in (-2.0, 0.0, 0.5, 1.5):
                res = layer.apply(obs, proposal)
                assert not res.overridden and res.accel_mps2 == proposal and res.cause == ""


def test_no_lead_passes_the_proposal() -> None:
    res = SafetyLayer(CONTROLLER, VEHICLE).apply(observation(speed_mps=20.0), 1.2)
    assert (res.accel_mps2, res.overridden, res.safe_gap_m) == (1.2, False, math.inf)


def test_emergency_brakes_hard_when_the_gap_is_already_too_short() -> None:
    layer = SafetyLayer(CONTROLLER, VEHICLE)
    res = layer.apply(observation(speed_mps=20.0, lead=LeadVehicle("lead", 8.0, 10.0)), 0.0)
    assert res.overridden and res.cause == "gap_below_safe_distance"
    assert res.accel_mps2 == -VEHICLE.max_brake_decel_mps2
    assert res.safe_gap_m > 8.0


def test_non_finite_command_brakes_with_cause() -> None:
    res = SafetyLayer(CONTROLLER, VEHICLE).apply(observation(), math.nan)
    assert (
        res.overridden
        and res.cause == "non_finite_command"
        and res.accel_mps2 == -VEHICLE.max_brake_decel_mps2
    )


def test_stopped_ego_does_not_creep_into_a_stopped_lead() -> None:
    layer = SafetyLayer(CONTROLLER, VEHICLE)
    res = layer.apply(observation(speed_mps=0.0, lead=LeadVehicle("lead", 1.9, 0.0)), 1.0)
    assert res.overridden and res.accel_mps2 < 0.0
    res = layer.apply(observation(speed_mps=0.0, lead=LeadVehicle("lead", 6.0, 0.0)), 1.0)
    assert not res.overridden


def test_safe_gap_formula() -> None:
    # 20 m/s behind a lead at 20 m/s: margin + reaction distance only (same braking).
    assert safe_gap_m(20.0, 20.0, 0.1, 8.0, 8.0, 2.0) == pytest.approx(4.0)
    # Behind a stopped car: margin + 2 m + 25 m braking distance.
    assert safe_gap_m(20.0, 0.0, 0.1, 8.0, 8.0, 2.0) == pytest.approx(29.0)
    # The bound on the next speed matches the safe gap: at the safe gap itself only full braking is
    # admissible; one period of travel (v dt = 2 m) more and holding the speed is exactly admissible.
    v_at_safe_gap = max_safe_speed_mps(29.0, 20.0, 0.0, 0.1, 0.1, 8.0, 8.0, 2.0)
    assert v_at_safe_gap == pytest.approx(20.0 - 8.0 * 0.1, abs=0.05)
    assert max_safe_speed_mps(31.0, 20.0, 0.0, 0.1, 0.1, 8.0, 8.0, 2.0) == pytest.approx(20.0)


def test_a_longer_reaction_time_widens_the_safe_gap() -> None:
    quick = SafetyLayer(CONTROLLER, VEHICLE)
    slow = SafetyLayer(CONTROLLER, VEHICLE, SafetyParams(reaction_time_s=1.0))
    assert slow.safe_gap_m(20.0, 20.0) == pytest.approx(quick.safe_gap_m(20.0, 20.0) + 18.0)


@settings(max_examples=60, deadline=None)
@given(
    speed=st.floats(0.0, 35.0),
    lead_speed=st.floats(0.0, 35.0),
    extra_gap=st.floats(0.0, 30.0),
    proposal=st.floats(-8.0, 3.0),
    brake_at=st.floats(0.0, 3.0),
)
def test_from_a_safe_state_no_collision_whatever_the_lead_does(
    speed: float, lead_speed: float, extra_gap: float, proposal: float, brake_at: float
) -> None:
    """Start at (or beyond) the safe gap; a mode proposes a constant acceleration; the lead brakes at -8 m/s^2
    at ``brake_at``. The safety layer keeps the gap positive (Gipps' invariant)."""
    layer = SafetyLayer(CONTROLLER, VEHICLE)
    gap0 = max(0.5, layer.safe_gap_m(speed, lead_speed)) + extra_gap + speed * DT_S
    s, v = 0.0, speed
    sl, vl = gap0 + VEHICLE.length_m, lead_speed
    for k in range(200):
        t = k * DT_S
        gap = sl - VEHICLE.length_m - s
        assert gap > 0.0
        obs = observation(speed_mps=v, lead=LeadVehicle("lead", gap, vl), t_s=t)
        res = layer.apply(obs, proposal)
        s, v, _ = dynamics.step(VEHICLE, s, v, res.accel_mps2, 0.0, DT_S)
        sl, vl, _ = dynamics.step(VEHICLE, sl, vl, -8.0 if t >= brake_at else 0.0, 0.0, DT_S)
    assert sl - VEHICLE.length_m - s > 0.0
