"""Pass-at-Green: keeps its speed when that arrives in green, picks the cheaper feasible pass, keeps the green
margins, clears a yellow only when it can, and follows its plan without re-planning."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecodrive.control.modes.pass_at_green import PassAtGreen
from ecodrive.control.modes.pass_planning import (
    PassAtGreenParams,
    PassCandidate,
    choose_pass,
    pass_candidates,
    plan_pass,
)
from ecodrive.control.modes.transition import TransitionState
from ecodrive.control.modes.v2i_common import green_windows
from ecodrive.control.types import ControllerParams
from ecodrive.route import Route, Signal
from ecodrive.scenario import scenario_from_dict
from ecodrive.vehicle.fuel import FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams

from .harness import ConstantReference, observation, red_light_violations, run_signal, spat_message

PARAMS = ControllerParams()
CAR = VehicleParams()
FUEL = get_fuel_model("paper", CAR)
LIMIT_MPS = 20.0
PAG = PassAtGreenParams()


@pytest.mark.parametrize(
    ("v0", "offset_s", "state_now", "why"),
    [
        (15.0, 0.0, "G", "green now, arrives 13.3 s later with 31 s of green left"),
        (12.0, -20.0, "G", "green now, 25 s of green left, arrives after 16.7 s"),
        (15.0, 4.0, "R", "red now for 4 s more, arrives 9.3 s after green starts"),
        (8.0, 20.0, "R", "red now for 20 s more, arrives 5 s after green starts"),
    ],
)
def test_keeps_its_speed_when_it_would_arrive_in_green_anyway(
    v0: float, offset_s: float, state_now: str, why: str
) -> None:
    signal = Signal("tl", 200.0, 90.0, 45.0, 4.0, offset_s)
    assert signal.state_at(0.0) == state_now
    pag = PassAtGreen(PARAMS, CAR, ConstantReference(v0))
    trace = run_signal(signal, v0, pag=pag, reference_mps=v0)
    _, s, v, a = trace.arrays()
    before_line = s[:-1] < signal.position_m
    assert set(np.array(trace.mode)[before_line]) == {"pass-at-green"}, why
    assert np.max(np.abs(v[:-1][before_line] - v0)) < 1e-9, why
    assert np.max(np.abs(a[before_line])) < 1e-9, why
    assert pag.plans_made == 1, "a kept speed needs no re-planning"
    assert not red_light_violations(trace, signal, CAR.length_m)


def _cheapest_by_option(cands: list[PassCandidate]) -> dict[str, PassCandidate]:
    out: dict[str, PassCandidate] = {}
    for c in cands:
        if c.option not in out or c.cost_g < out[c.option].cost_g:
            out[c.option] = c
    return out


def _fuel_independent(
    c: PassCandidate, d_line: float, v_after: float, horizon_m: float, model: FuelModel
) -> float:
    """The candidate's fuel over ``horizon_m`` past the start, re-integrated at 10 ms: its profile to the line,
    the Transition State back to ``v_after`` and the hold."""
    dt = 0.01
    t_line = c.profile.time_at_distance(d_line)
    t = np.arange(0.0, t_line, dt) + dt / 2
    _, v, a = c.profile.sample(t)
    fuel = float(np.sum(model.rate_g_s(v, a))) * dt
    v_line = c.profile.speed_at(t_line)
    tr = TransitionState(v_line, v_after, 0.0)
    tt = np.arange(0.0, tr.duration_s, dt) + dt / 2
    vt = np.array([tr.speed_at(x) for x in tt])
    at = np.array([tr.accel_at(x) for x in tt])
    fuel += float(np.sum(model.rate_g_s(vt, at))) * dt
    hold_m = horizon_m - d_line - float(np.sum(vt)) * dt
    assert hold_m > -0.5
    return fuel + float(model.rate_g_s(v_after, 0.0)) * max(hold_m, 0.0) / v_after


def test_chooses_the_cheaper_of_two_feasible_options() -> None:
    """246 m from a light whose green ends in 17 s (then 4 s yellow, 26 s red), at 9 m/s: it can accelerate to
    pass in this green or slow down to pass in the next. Fuel alone favours slowing down; with the DP's price of
    time, accelerating is cheaper. Either way PaG takes the cheaper one."""
    d, v0 = 246.0, 9.0
    signal = Signal("tl", d, 60.0, 30.0, 4.0, 17.0 - 30.0)
    msg = spat_message(signal, 0.0, d)
    chosen = {}
    for w in (0.0, 0.8):
        pag = PassAtGreenParams(time_weight_g_per_s=w)
        cands = pass_candidates(
            d, 0.0, v0, 0.0, LIMIT_MPS, green_windows(msg, 0.0, 3, 10.0), PARAMS, pag, FUEL, v0
        )
        best = _cheapest_by_option(cands)
        assert set(best) == {"accelerate", "decelerate"}, "both options must be feasible here"
        plan = plan_pass(
            d, 0.0, v0, 0.0, LIMIT_MPS, msg, PARAMS, pag, FUEL, v0, vehicle_length_m=CAR.length_m
        )
        assert plan is not None
        assert plan.cost_g == min(c.cost_g for c in cands)
        other = best["decelerate" if plan.option == "accelerate" else "accelerate"]
        assert plan.cost_g < other.cost_g
        chosen[w] = (plan, other)
    fuel_only, other = chosen[0.0]
    assert fuel_only.option == "decelerate"
    assert chosen[0.8][0].option == "accelerate"
    # the fuel ordering holds when re-integrated independently over the same distance
    horizon = d + 4.0 * abs(LIMIT_MPS - v0) * LIMIT_MPS
    f_chosen = _fuel_independent(fuel_only, d, v0, horizon, FUEL)
    f_other = _fuel_independent(other, d, v0, horizon, FUEL)
    assert f_chosen < f_other


def test_arrives_later_in_the_window_only_where_that_saves_fuel() -> None:
    """285 m from a light whose green ends in 23 s, at 8 m/s: keeping the speed is too slow. Accelerating just
    enough arrives later in the window than accelerating to the limit, and burns less fuel for it (with a time
    weight of 0.8 g/s, at which the fuel saved outweighs the time lost; at the default 1.5 g/s the earliest pass
    wins here)."""
    d, v0 = 285.0, 8.0
    pag = dataclasses.replace(PAG, time_weight_g_per_s=0.8)
    signal = Signal("tl", d, 65.0, 30.0, 4.0, 23.0 - 30.0)
    msg = spat_message(signal, 0.0, d)
    cands = pass_candidates(
        d, 0.0, v0, 0.0, LIMIT_MPS, green_windows(msg, 0.0, 3, 10.0), PARAMS, pag, FUEL, v0
    )
    best = choose_pass(cands)
    assert best is not None and best.option == "accelerate"
    earlier = [c for c in cands if c.window == best.window and c.arrival_time_s < best.arrival_time_s - 1e-6]
    assert earlier, "the chosen pass should not be the earliest one here"
    assert all(best.fuel_g < c.fuel_g for c in earlier), "a later arrival was chosen without saving fuel"
    assert best.target_speed_mps < LIMIT_MPS - 1.0


windows_cases = st.tuples(
    st.floats(60.0, 300.0),  # distance
    st.floats(5.0, 20.0),  # speed
    st.floats(-1.0, 1.0),  # acceleration
    st.floats(15.0, 60.0),  # green
    st.floats(10.0, 60.0),  # red
    st.floats(0.0, 1.0),  # phase fraction
)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(case=windows_cases)
def test_every_planned_pass_keeps_the_margins_and_the_limits(
    case: tuple[float, float, float, float, float, float],
) -> None:
    d, v0, a0, green, red, frac = case
    cycle = green + 4.0 + red
    signal = Signal("tl", d, cycle, green, 4.0, -frac * cycle)
    msg = spat_message(signal, 0.0, d)
    pag = PassAtGreenParams()
    cands = pass_candidates(
        d, 0.0, v0, a0, LIMIT_MPS, green_windows(msg, 0.0, 3, 10.0), PARAMS, pag, FUEL, v0
    )
    for c in cands:
        arrival = c.profile.time_at_distance(d)
        assert arrival == pytest.approx(c.arrival_time_s)
        assert signal.state_at(arrival) == "G"
        assert signal.phase_time_s(arrival) >= pag.green_start_margin_s - 1e-6
        assert signal.time_to_switch_s(arrival) >= pag.green_end_margin_s - 1e-6
        assert c.profile.max_abs_jerk_mps3 <= PARAMS.jerk_limit_mps3 + 1e-9
        lo, hi = c.profile.accel_range_mps2
        assert lo >= -PARAMS.comfort_decel_mps2 - 1e-9
        assert hi <= max(PARAMS.comfort_accel_mps2, a0) + 1e-9
        assert pag.min_pass_speed_mps - 1e-9 <= c.target_speed_mps <= LIMIT_MPS + 1e-9
    best = choose_pass(cands)
    if any(c.option == "keep" for c in cands):
        assert best is not None and best.option == "keep"


def test_passes_a_yellow_it_can_clear_and_stops_for_one_it_cannot() -> None:
    signal = Signal("tl", 100.0, 60.0, 30.0, 4.0, 0.0)
    # 20 m before the line at 15 m/s, 3.5 s of yellow left: no comfortable stop, the rear clears in 1.7 s
    t = 30.5
    msg = spat_message(signal, t, 20.0)
    assert msg.state == "Y"
    plan = plan_pass(
        20.0, t, 15.0, 0.0, LIMIT_MPS, msg, PARAMS, PAG, FUEL, 15.0, vehicle_length_m=CAR.length_m
    )
    assert plan is not None and plan.option == "keep"
    # 30 m before the line, 1.5 s of yellow left: the rear would clear after 2.3 s, so no pass ...
    t = 32.5
    msg = spat_message(signal, t, 30.0)
    assert (
        plan_pass(30.0, t, 15.0, 0.0, LIMIT_MPS, msg, PARAMS, PAG, FUEL, 15.0, vehicle_length_m=CAR.length_m)
        is None
    )
    # ... and in closed loop the ego stops before the line (hard, but it can) and never enters on red
    trace = run_signal(signal, 15.0, s0_m=70.0, t0_s=t)
    assert not red_light_violations(trace, signal, CAR.length_m)
    _, s, v, _ = trace.arrays()
    stopped = s[v < PARAMS.stop_speed_mps]
    assert len(stopped) and stopped.max() <= signal.position_m


def test_follows_its_plan_without_re_planning() -> None:
    """Slowing down for the next green: one plan, then tracking (no chattering between options)."""
    signal = Signal("tl", 250.0, 90.0, 45.0, 4.0, 30.0)  # red until t = 30 s
    pag = PassAtGreen(PARAMS, CAR, ConstantReference(15.0))
    trace = run_signal(signal, 15.0, pag=pag)
    t_cross = trace.crossing_time_s(signal.position_m)
    assert t_cross is not None
    assert 31.0 - 0.05 <= t_cross <= 31.0 + 0.05, "arrives 1 s after the green starts, as planned"
    assert pag.plans_made == 1
    reasons = {r for r, m in zip(trace.reason, trace.mode, strict=True) if m == "pass-at-green"}
    assert len(reasons) == 1


def test_is_inactive_without_a_signal_in_range_and_forgets_on_reset() -> None:
    pag = PassAtGreen(PARAMS, CAR)
    rec = pag.decide(observation(0.0, 0.0, 10.0, 0.0, LIMIT_MPS))
    assert not rec.applies
    signal = Signal("tl", 200.0, 90.0, 45.0, 4.0, 0.0)
    obs = observation(0.0, 0.0, 15.0, 0.0, LIMIT_MPS, (spat_message(signal, 0.0, 200.0),))
    assert pag.decide(obs).applies
    assert pag.plan is not None
    pag.reset()
    assert pag.plan is None and pag.plans_made == 0


def test_with_the_map_no_pass_is_planned_above_a_lower_limit_before_the_line() -> None:
    """A 25 mph zone starts 100 m before the light: from the map, PaG caps its passes at the zone's limit; from
    the limit at the ego alone it would keep 15 m/s through the zone."""
    line, zone = 250.0, 150.0
    data = {
        "name": "zone",
        "route": {
            "lanes_per_direction": 1,
            "start_elevation_m": 0.0,
            "segments": [
                {"length_m": zone, "speed_limit_mph": 45.0},
                {"length_m": line + 100.0 - zone, "speed_limit_mph": 25.0},
            ],
            "stop_signs": [],
            "signals": [{"position_m": line, "cycle_s": 90.0, "green_s": 45.0, "yellow_s": 4.0}],
        },
    }
    route = Route.from_scenario(scenario_from_dict(data))
    low = float(route.speed_limit_mps(zone + 1.0))
    signal = Signal("tl", line, 90.0, 45.0, 4.0, 0.0)  # green for 45 s: keeping 15 m/s would pass
    for limits, expect_capped in ((route, True), (None, False)):
        pag = PassAtGreen(PARAMS, CAR, ConstantReference(15.0), limits=limits)
        trace = run_signal(signal, 15.0, pag=pag)
        _, s, v, _ = trace.arrays()
        in_zone = (s >= zone) & (s <= line)
        assert not red_light_violations(trace, signal, CAR.length_m)
        if expect_capped:
            assert v[in_zone].max() <= low + 1e-6
        else:
            assert v[in_zone].max() == pytest.approx(15.0)
