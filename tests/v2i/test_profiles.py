"""Jerk-limited profiles: exact end states, jerk and acceleration within the limits, no negative speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecodrive.control.modes.profiles import (
    JerkProfile,
    cruise_then_stop,
    speed_change,
    stop_at,
    stop_distance_m,
)

JERK = 2.0
A_UP = 1.5
A_DOWN = 2.0
TOL = 1e-9

speeds = st.floats(0.0, 25.0)
accels = st.floats(-A_DOWN, A_UP)


def _numeric_limits(p: JerkProfile, horizon_s: float) -> tuple[float, float, float, float]:
    """(max |jerk|, min accel, max accel, min speed) from a fine sampling, independent of the knots."""
    dt = 1e-3
    t = np.arange(0.0, horizon_s, dt)
    _, v, a = p.sample(t)
    jerk = np.diff(a) / dt
    return float(np.max(np.abs(jerk), initial=0.0)), float(a.min()), float(a.max()), float(v.min())


@settings(max_examples=150, derandomize=True, deadline=None)
@given(v0=speeds, a0=accels, v1=speeds)
def test_speed_change_reaches_the_target_within_the_limits(v0: float, a0: float, v1: float) -> None:
    p = speed_change(v0, a0, v1, A_UP, A_DOWN, JERK)
    assert p.end_speed_mps == pytest.approx(v1, abs=1e-7)
    assert abs(p.a_knots_mps2[-1]) < 1e-7
    assert p.max_abs_jerk_mps3 <= JERK + TOL
    lo, hi = p.accel_range_mps2
    assert lo >= -A_DOWN - 1e-9 and hi <= A_UP + 1e-9
    jerk, a_min, a_max, v_min = _numeric_limits(p, p.duration_s + 0.5)
    assert jerk <= JERK * (1 + 1e-6)
    assert a_min >= -A_DOWN - 1e-9 and a_max <= A_UP + 1e-9
    assert v_min >= -1e-9
    assert p.min_speed_mps >= -1e-9
    if a0 >= 0 or v0 >= a0 * a0 / (2 * JERK):  # a start deceleration only changes near rest
        assert p.a0_mps2 == a0


@settings(max_examples=100, derandomize=True, deadline=None)
@given(v0=st.floats(0.5, 25.0), a0=st.floats(-1.0, 1.0), extra_m=st.floats(0.0, 300.0))
def test_stop_at_ends_at_rest_exactly_at_the_distance(v0: float, a0: float, extra_m: float) -> None:
    d_min = stop_distance_m(v0, a0, A_DOWN, JERK)
    distance = d_min + extra_m
    p = stop_at(v0, a0, distance, 0.5, A_DOWN, JERK, accel_max_mps2=A_UP)
    assert p is not None
    assert p.end_speed_mps == pytest.approx(0.0, abs=1e-7)
    assert p.end_distance_m == pytest.approx(distance, abs=1e-6)
    assert p.max_abs_jerk_mps3 <= JERK + TOL
    lo, hi = p.accel_range_mps2
    assert lo >= -A_DOWN - 1e-9 and hi <= max(a0, 0.0, A_UP) + 1e-9
    assert p.min_speed_mps >= -1e-9
    # the speed never rises when the ego already cruises above the creep speed (no needless acceleration)
    if a0 <= 0 and v0 >= 1.0:
        _, v, _ = p.sample(np.linspace(0, p.duration_s, 400))
        assert np.all(np.diff(v) <= 1e-9)


def test_stop_at_refuses_a_distance_shorter_than_the_hardest_stop() -> None:
    d_min = stop_distance_m(15.0, 0.0, A_DOWN, JERK)
    assert stop_at(15.0, 0.0, d_min - 1.0, 0.5, A_DOWN, JERK) is None
    assert stop_at(15.0, 0.0, d_min + 1e-3, 0.5, A_DOWN, JERK) is not None


def test_stop_distance_matches_the_closed_form() -> None:
    # symmetric trapezoidal deceleration from rest acceleration: D = v/2 (d/j + v/d)
    v, d = 15.0, 2.0
    assert stop_distance_m(v, 0.0, d, JERK) == pytest.approx(v / 2 * (d / JERK + v / d))


def test_cruise_then_stop_holds_the_speed_then_stops_at_the_distance() -> None:
    p = cruise_then_stop(12.0, 0.0, 12.0, 200.0, 1.0, A_UP, A_DOWN, JERK)
    assert p is not None
    assert p.end_distance_m == pytest.approx(200.0)
    assert p.end_speed_mps == pytest.approx(0.0, abs=1e-9)
    assert p.accel_range_mps2[0] == pytest.approx(-1.0)
    assert cruise_then_stop(12.0, 0.0, 12.0, 50.0, 1.0, A_UP, A_DOWN, JERK) is None


@settings(max_examples=60, derandomize=True, deadline=None)
@given(v0=speeds, a0=accels, v1=st.floats(0.5, 25.0), frac=st.floats(0.0, 1.0))
def test_time_at_distance_inverts_distance_at(v0: float, a0: float, v1: float, frac: float) -> None:
    p = speed_change(v0, a0, v1, A_UP, A_DOWN, JERK)
    target = frac * (p.end_distance_m + 50.0)
    t = p.time_at_distance(target)
    assert math.isfinite(t)
    assert p.distance_at(t) == pytest.approx(target, abs=1e-6)


def test_state_and_sample_agree_and_the_profile_holds_after_its_phases() -> None:
    p = speed_change(10.0, 0.3, 4.0, A_UP, A_DOWN, JERK)
    times = np.array([0.0, 0.37, 1.2, p.duration_s - 0.01, p.duration_s + 3.0])
    s, v, a = p.sample(times)
    for k, t in enumerate(times):
        assert p.state_at(float(t)) == pytest.approx((s[k], v[k], a[k]))
    assert v[-1] == pytest.approx(4.0)
    assert a[-1] == 0.0
    assert s[-1] == pytest.approx(p.end_distance_m + 3.0 * 4.0)
