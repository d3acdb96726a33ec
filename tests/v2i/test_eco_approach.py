"""Eco-Approach: stops within 0.5 m before the line (never beyond it), glides through the next green when it can,
idles less than a late stop, and never enters on red."""

from __future__ import annotations

import numpy as np
import pytest

from ecodrive.control.modes.eco_approach import EcoApproach, EcoApproachParams, plan_glide, plan_stop
from ecodrive.control.modes.profiles import stop_distance_m
from ecodrive.control.modes.v2i_common import green_windows
from ecodrive.control.types import ControllerParams
from ecodrive.route import Signal
from ecodrive.vehicle.params import VehicleParams

from .harness import observation, red_light_violations, run_signal, spat_message

PARAMS = ControllerParams()
CAR = VehicleParams()


def _long_red(position_m: float, red_left_s: float) -> Signal:
    """A light that is red for ``red_left_s`` more seconds at t = 0 (40 s green, 4 s yellow, a red of at least
    ``red_left_s``)."""
    return Signal("tl", position_m, 44.0 + red_left_s + 10.0, 40.0, 4.0, red_left_s)


@pytest.mark.parametrize(
    ("d0", "v0"), [(150.0, 15.0), (250.0, 20.0), (120.0, 12.0), (300.0, 8.0), (70.0, 10.0)]
)
def test_stops_within_half_a_metre_before_the_line_and_waits_for_green(d0: float, v0: float) -> None:
    red_s = 160.0  # longer than a glide at the creep speed over 300 m
    signal = _long_red(d0, red_s)
    trace = run_signal(signal, v0, t_max_s=300.0)
    t, s, v, a = trace.arrays()
    stopped = v < PARAMS.stop_speed_mps
    assert stopped.any(), "a 160 s red cannot be glided through"
    assert np.all(s[stopped] <= signal.position_m), "stopped beyond the line"
    assert np.all(s[stopped] >= signal.position_m - 0.5), "stopped more than 0.5 m before the line"
    first_rest = int(np.flatnonzero(stopped)[0])
    assert t[first_rest] < red_s
    # at rest until the green, then across in green
    waiting = (t >= t[first_rest]) & (t < red_s)
    assert np.all(v[waiting] < PARAMS.stop_speed_mps)
    assert np.ptp(s[waiting]) < 0.01, "crept while waiting"
    assert not red_light_violations(trace, signal, CAR.length_m)
    assert trace.crossing_time_s(signal.position_m) is not None
    before = s[:-1] < signal.position_m
    assert np.all(a[before] >= -PARAMS.comfort_decel_mps2 - 1e-9)
    assert np.all(a[before] <= PARAMS.comfort_accel_mps2 + 1e-9)


def test_glides_through_the_next_green_without_stopping_when_it_can() -> None:
    # 250 m at 15 m/s, green in 60 s: too slow for Pass-at-Green (4.1 m/s average), fine for a glide
    signal = _long_red(250.0, 60.0)
    approach = EcoApproach(PARAMS, CAR)
    trace = run_signal(signal, 15.0, approach=approach)
    _, s, v, _ = trace.arrays()
    assert "eco-approach" in trace.modes_used()
    assert any(r.startswith("glide") for r in trace.reason)
    before = s[:-1] < signal.position_m
    assert v[:-1][before].min() >= EcoApproachParams().min_glide_speed_mps - 1e-6, (
        "stopped although it could glide"
    )
    t_cross = trace.crossing_time_s(signal.position_m)
    assert t_cross is not None
    assert 61.0 - 0.1 <= t_cross <= 61.0 + 0.5, "reaches the line just after the green starts (1 s margin)"


def test_idles_less_than_a_late_comfort_stop() -> None:
    d0, v0, red_left = 200.0, 15.0, 90.0
    signal = _long_red(d0, red_left)
    trace = run_signal(signal, v0)
    t, _, v, _ = trace.arrays()
    t_rest = float(t[np.flatnonzero(v < PARAMS.stop_speed_mps)[0]])
    # the baseline: cruise at v0, then a jerk-limited comfort stop at the line
    brake_m = stop_distance_m(v0, 0.0, PARAMS.comfort_decel_mps2, PARAMS.jerk_limit_mps3)
    t_rest_late = (d0 - brake_m) / v0 + v0 / PARAMS.comfort_decel_mps2 + PARAMS.comfort_decel_mps2 / 2.0
    assert t_rest > t_rest_late + 5.0, "the approach should come to rest much later (less idling)"


def test_never_goes_beyond_the_line_when_the_red_is_seen_late() -> None:
    """SPaT received only 45 m before a red light at 15 m/s: the comfort limits are not enough; it brakes harder
    (within the braking limit) and stops before the line."""
    signal = _long_red(200.0, 80.0)
    trace = run_signal(signal, 15.0, spat_range_m=45.0)
    _, s, v, a = trace.arrays()
    assert not red_light_violations(trace, signal, CAR.length_m)
    stopped = s[v < PARAMS.stop_speed_mps]
    assert len(stopped) and stopped.max() <= signal.position_m
    assert stopped.min() >= signal.position_m - 0.5
    assert a.min() >= -PARAMS.max_brake_decel_mps2 - 1e-9
    assert a.min() < -PARAMS.comfort_decel_mps2, "the late stop needs more than the comfort deceleration"


def test_plans_are_jerk_limited_and_end_where_they_should() -> None:
    ap = EcoApproachParams()
    signal = _long_red(180.0, 50.0)
    msg = spat_message(signal, 0.0, 180.0)
    windows = green_windows(msg, 0.0, 3, 10.0)
    stop = plan_stop(180.0, 0.0, 14.0, 0.0, PARAMS, ap, PARAMS.comfort_accel_mps2)
    assert stop is not None and stop.kind == "stop" and not stop.emergency
    assert stop.profile.end_distance_m == pytest.approx(180.0 - ap.stop_target_before_line_m)
    assert stop.profile.end_speed_mps == pytest.approx(0.0, abs=1e-9)
    glide = plan_glide(400.0, 0.0, 14.0, 0.0, 20.0, windows, PARAMS, ap, PARAMS.comfort_accel_mps2)
    assert glide is not None and glide.kind == "glide"
    assert glide.arrival_time_s == pytest.approx(51.0, abs=1e-3)
    for p in (stop.profile, glide.profile):
        assert p.max_abs_jerk_mps3 <= PARAMS.jerk_limit_mps3 + 1e-9
        lo, hi = p.accel_range_mps2
        assert lo >= -PARAMS.comfort_decel_mps2 - 1e-9 and hi <= PARAMS.comfort_accel_mps2 + 1e-9


def test_holds_the_ego_at_the_line_until_it_is_asked_to_depart() -> None:
    approach = EcoApproach(PARAMS, CAR)
    signal = _long_red(100.0, 30.0)
    obs = observation(10.0, 99.75, 0.05, -0.5, 20.0, (spat_message(signal, 10.0, 0.25),))
    assert approach.stopped_at_line(obs)
    rec = approach.decide(obs)
    assert rec.speed_mps == 0.0
    assert rec.accel_mps2 == pytest.approx(-0.5), "brings the last 0.05 m/s to rest within one period"
    assert rec.reason == "waiting for green"
