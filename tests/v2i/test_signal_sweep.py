"""Closed loop over 200 random approaches to a fixed-time light: never in on red, never beyond the line, stops within
0.5 m of it, comfort limits and jerk respected, no re-planning beyond the signal's own changes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ecodrive.control.modes.eco_approach import EcoApproach
from ecodrive.control.modes.pass_at_green import PassAtGreen
from ecodrive.control.modes.profiles import stop_distance_m
from ecodrive.control.types import ControllerParams
from ecodrive.route import Signal
from ecodrive.vehicle.params import VehicleParams

from .harness import DT_S, red_light_violations, run_signal

PARAMS = ControllerParams()
CAR = VehicleParams()
MAX_RANGE_M = 300.0

approaches = st.fixed_dictionaries(
    {
        "v0": st.floats(5.0, 20.0),
        "a0": st.floats(-1.0, 1.0),
        "room": st.floats(0.0, 1.0),  # where between the comfort stopping distance and 300 m the ego starts
        "green": st.floats(15.0, 60.0),
        "red": st.floats(15.0, 60.0),
        "phase": st.floats(0.0, 1.0, exclude_max=True),
        "with_program": st.booleans(),
    }
)


@settings(max_examples=200, derandomize=True, deadline=None)
@given(case=approaches)
def test_no_red_light_violation_and_no_stop_line_overrun(case: dict[str, float]) -> None:
    v0, a0 = case["v0"], case["a0"]
    # start where a comfortable stop is still possible, as when the light comes into V2I range
    d_min = stop_distance_m(v0, a0, PARAMS.comfort_decel_mps2, PARAMS.jerk_limit_mps3) + 1.0
    d0 = d_min + case["room"] * (MAX_RANGE_M - d_min)
    cycle = case["green"] + 4.0 + case["red"]
    signal = Signal("tl", d0, cycle, case["green"], 4.0, case["phase"] * cycle)
    pag, approach = PassAtGreen(PARAMS, CAR), EcoApproach(PARAMS, CAR)
    trace = run_signal(
        signal,
        v0,
        a0_mps2=a0,
        pag=pag,
        approach=approach,
        with_program=bool(case["with_program"]),
        t_max_s=400.0,
    )
    t, s, v, a = trace.arrays()

    assert not red_light_violations(trace, signal, CAR.length_m)
    t_cross = trace.crossing_time_s(signal.position_m)
    assert t_cross is not None, "never crossed the line"
    before = t < t_cross
    stopped = before & (v < PARAMS.stop_speed_mps)
    assert np.all(s[stopped] <= signal.position_m), "stood beyond the line"
    assert np.all(s[stopped] >= signal.position_m - 0.5), "stopped more than 0.5 m before the line"
    assert np.all(a >= -PARAMS.comfort_decel_mps2 - 1e-9)
    assert np.all(a <= PARAMS.comfort_accel_mps2 + 1e-9)
    moving = (v[:-2] > PARAMS.stop_speed_mps) & (v[1:-1] > PARAMS.stop_speed_mps)
    jerk = np.abs(np.diff(a)) / DT_S
    assert np.all(jerk[moving[: len(jerk)]] <= PARAMS.jerk_limit_mps3 + 1e-6)
    # stable: a plan for the start and the hand-over, plus at most one per change of the signal's state
    states = [signal.state_at(x) for x in t[before]]
    changes = sum(1 for k in range(1, len(states)) if states[k] != states[k - 1])
    assert pag.plans_made + approach.plans_made <= 2 + changes
