"""Eco-Stop: a full stop within 0.5 m before the STOP line, the full 5 s wait at rest, then readiness to depart."""

from __future__ import annotations

import numpy as np
import pytest

from ecodrive.control.modes.eco_stop import EcoStop, EcoStopParams, plan_stop_sign, stop_candidates
from ecodrive.control.types import ControllerParams, StopSignAhead
from ecodrive.route import Route
from ecodrive.scenario import scenario_from_dict
from ecodrive.vehicle.fuel import get_fuel_model
from ecodrive.vehicle.params import VehicleParams

from .harness import DT_S, observation, run_stop_sign

PARAMS = ControllerParams()
CAR = VehicleParams()
FUEL = get_fuel_model("paper", CAR)


@pytest.mark.parametrize(("d0", "v0"), [(200.0, 11.0), (80.0, 11.0), (300.0, 15.0), (60.0, 8.0), (30.0, 2.0)])
def test_stops_at_the_line_waits_five_seconds_then_departs(d0: float, v0: float) -> None:
    trace, eco_stop = run_stop_sign(d0, v0)
    t, s, v, a = trace.arrays()
    stopped = np.flatnonzero(v < PARAMS.stop_speed_mps)
    assert len(stopped), "never stopped"
    k = int(stopped[0])
    assert d0 - 0.5 <= s[k] <= d0, f"full stop {d0 - s[k]:.3f} m before the line"
    departs = trace.mode.index("eco-departure")
    assert t[departs] - t[k] >= PARAMS.stop_sign_wait_s - 1e-9, "left before the 5 s wait was over"
    assert t[departs] - t[k] <= PARAMS.stop_sign_wait_s + DT_S + 1e-9, "waited longer than needed"
    # at rest during the whole wait, never beyond the line before departing
    assert np.all(v[k:departs] < PARAMS.stop_speed_mps)
    assert np.ptp(s[k:departs]) < 0.01
    assert np.all(s[:departs] <= d0)
    assert eco_stop.ready_to_depart
    assert trace.crossing_time_s(d0) is not None, "departed and crossed the line"
    assert np.all(a >= -PARAMS.comfort_decel_mps2 - 1e-9)
    assert np.all(a <= PARAMS.comfort_accel_mps2 + 1e-9)
    moving = (v[:-2] > PARAMS.stop_speed_mps) & (v[1:-1] > PARAMS.stop_speed_mps)
    jerk = np.abs(np.diff(a)) / DT_S
    assert np.all(jerk[moving[: len(jerk)]] <= PARAMS.jerk_limit_mps3 + 1e-6)


@pytest.mark.parametrize(("d0", "v0"), [(150.0, 15.0), (60.0, 11.0), (300.0, 20.0), (25.0, 5.0)])
def test_takes_the_cheapest_candidate_and_every_candidate_is_smooth(d0: float, v0: float) -> None:
    sp = EcoStopParams()
    cands = stop_candidates(d0, v0, 0.0, PARAMS, sp, FUEL)
    assert len(cands) >= 2
    best = plan_stop_sign(d0, v0, 0.0, PARAMS, sp, FUEL)
    assert best is not None and best.cost_g == min(c.cost_g for c in cands)
    for c in cands:
        p = c.profile
        assert p.end_distance_m == pytest.approx(d0 - sp.stop_target_before_line_m, abs=1e-6)
        assert p.end_speed_mps == pytest.approx(0.0, abs=1e-7)
        assert p.max_abs_jerk_mps3 <= PARAMS.jerk_limit_mps3 + 1e-9
        lo, hi = p.accel_range_mps2
        assert lo >= -PARAMS.comfort_decel_mps2 - 1e-9 and hi <= 1e-9
        assert not c.emergency


def test_the_time_weight_moves_the_braking_point() -> None:
    """Priced by fuel alone, a high-speed stop brakes early and gently (fuel cut-off costs only the idle rate);
    with a high price of time it cruises longer and brakes at the comfort limit."""
    fuel_only = plan_stop_sign(250.0, 18.0, 0.0, PARAMS, EcoStopParams(time_weight_g_per_s=0.0), FUEL)
    hurried = plan_stop_sign(250.0, 18.0, 0.0, PARAMS, EcoStopParams(time_weight_g_per_s=2.0), FUEL)
    assert fuel_only is not None and hurried is not None
    assert fuel_only.fuel_g < hurried.fuel_g
    assert fuel_only.profile.duration_s > hurried.profile.duration_s
    assert hurried.peak_decel_mps2 == pytest.approx(PARAMS.comfort_decel_mps2)


def test_is_inactive_far_away_and_forgets_a_sign_once_past_it() -> None:
    eco_stop = EcoStop(PARAMS, CAR)
    far = observation(0.0, 0.0, 15.0, 0.0, 20.0, stop_sign=StopSignAhead("s1", 1000.0))
    assert not eco_stop.decide(far).applies
    near = observation(0.0, 900.0, 15.0, 0.0, 20.0, stop_sign=StopSignAhead("s1", 100.0))
    assert eco_stop.decide(near).applies
    assert eco_stop.plan is not None
    other = observation(1.0, 1100.0, 15.0, 0.0, 20.0, stop_sign=StopSignAhead("s2", 100.0))
    eco_stop.decide(other)
    assert not eco_stop.ready_to_depart and eco_stop.stopped_since_s is None
    none = observation(2.0, 1300.0, 15.0, 0.0, 20.0)
    assert not eco_stop.decide(none).applies
    assert eco_stop.plan is None


def _zone_route(line_m: float, zone_start_m: float) -> Route:
    """45 mph up to ``zone_start_m``, then a 25 mph zone through the STOP line."""
    data = {
        "name": "zone",
        "route": {
            "lanes_per_direction": 1,
            "start_elevation_m": 0.0,
            "segments": [
                {"length_m": zone_start_m, "speed_limit_mph": 45.0},
                {"length_m": line_m + 100.0 - zone_start_m, "speed_limit_mph": 25.0},
            ],
            "stop_signs": [{"position_m": line_m}],
            "signals": [],
        },
    }
    return Route.from_scenario(scenario_from_dict(data))


def test_with_the_map_it_respects_a_lower_limit_before_the_sign() -> None:
    """A 25 mph zone starts 100 m before the STOP sign: with the speed limits from the map, the approach is
    already down to the zone's limit when it enters it."""
    line, zone = 300.0, 200.0
    route = _zone_route(line, zone)
    low = float(route.speed_limit_mps(zone + 1.0))
    with_map = EcoStop(PARAMS, CAR, limits=route)
    trace, _ = run_stop_sign(line, 19.0, speed_limit_mps=20.1, eco_stop=with_map)
    _, s, v, _ = trace.arrays()
    in_zone = (s >= zone) & (s <= line)
    assert v[in_zone].max() <= low + 1e-6
    without = EcoStop(PARAMS, CAR)
    trace, _ = run_stop_sign(line, 19.0, speed_limit_mps=20.1, eco_stop=without)
    _, s, v, _ = trace.arrays()
    in_zone = (s >= zone) & (s <= line)
    assert v[in_zone].max() > low + 1.0, "the test needs a case that the limit at the ego alone gets wrong"
