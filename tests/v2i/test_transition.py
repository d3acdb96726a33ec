"""The Transition State, eq. (17)-(20): continuous, smooth at the end, both directions, 4 |dv| seconds."""

from __future__ import annotations

import numpy as np
import pytest

from ecodrive.control.modes.transition import TransitionState, transition_duration_s

CASES = [(5.0, 15.0), (15.0, 5.0), (0.0, 11.2), (20.1, 11.2), (12.0, 12.5), (12.5, 12.0)]


def _sample(tr: TransitionState, dt_s: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    t = tr.t_trig_s + np.arange(-0.5, tr.duration_s + 1.0, dt_s)
    return t, np.array([tr.speed_at(x) for x in t])


@pytest.mark.parametrize(("v_trig", "v_target"), CASES)
def test_speed_is_continuous_and_moves_towards_the_target(v_trig: float, v_target: float) -> None:
    tr = TransitionState(v_trig, v_target, t_trig_s=30.0)
    t, v = _sample(tr)
    assert tr.speed_at(30.0) == pytest.approx(v_trig)
    # continuity: no jump bigger than the largest slope (3/4 m/s^2) allows over the sample step
    assert np.max(np.abs(np.diff(v))) <= 0.75 * 0.001 + 1e-9
    inside = (t > 30.0) & (t < 30.0 + tr.duration_s)
    steps = np.diff(v[inside])
    if v_target > v_trig:
        assert np.all(steps > 0), "a speed-up must raise the speed all along"
    else:
        assert np.all(steps < 0), "a speed-down must lower the speed all along (eq. 19-20 as intended)"
    assert np.all(v >= min(v_trig, v_target) - 1e-12)
    assert np.all(v <= max(v_trig, v_target) + 1e-12)


@pytest.mark.parametrize(("v_trig", "v_target"), CASES)
def test_acceleration_is_zero_at_the_end_and_matches_the_speed(v_trig: float, v_target: float) -> None:
    tr = TransitionState(v_trig, v_target, t_trig_s=2.0)
    t_end = 2.0 + tr.duration_s
    assert abs(tr.accel_at(t_end - 1e-6)) < 1e-6
    assert abs((tr.speed_at(t_end) - tr.speed_at(t_end - 1e-3)) / 1e-3) < 1e-3
    assert tr.accel_at(t_end + 1.0) == 0.0
    # the paper's cubic starts at 3/4 m/s^2 in the direction of the change
    assert tr.accel_at(2.0) == pytest.approx(0.75 * np.sign(v_target - v_trig))
    for x in np.linspace(2.0, t_end, 17)[1:-1]:
        numeric = (tr.speed_at(x + 1e-5) - tr.speed_at(x - 1e-5)) / 2e-5
        assert tr.accel_at(x) == pytest.approx(numeric, abs=1e-6)


@pytest.mark.parametrize(("v_trig", "v_target"), CASES)
def test_duration_is_four_seconds_per_mps(v_trig: float, v_target: float) -> None:
    tr = TransitionState(v_trig, v_target, t_trig_s=10.0)
    duration = 4.0 * abs(v_target - v_trig)
    assert tr.duration_s == pytest.approx(duration)
    assert transition_duration_s(v_trig, v_target) == pytest.approx(duration)
    assert not tr.done(10.0 + duration - 0.01)
    assert tr.done(10.0 + duration)
    # the cubic's shape fixes the speed at every fraction of the duration: 7/8 of the change at half time
    dv = v_target - v_trig
    assert tr.speed_at(10.0 + duration / 2) == pytest.approx(v_trig + 7 / 8 * dv)
    assert tr.speed_at(10.0 + 0.9 * duration) == pytest.approx(v_trig + 0.999 * dv)
    assert tr.speed_at(10.0 + duration) == pytest.approx(v_target)
    assert tr.speed_at(10.0 + duration + 100.0) == v_target


def test_speed_down_decreases_from_the_first_instant() -> None:
    """Read as the mirror of eq. (18), eq. (19) as printed would raise the speed here; the intended speed-down
    lowers it, and settles at the lower speed."""
    tr = TransitionState(v_trig_mps=18.0, v_target_mps=11.0, t_trig_s=0.0)
    assert tr.speed_at(0.1) < 18.0
    assert tr.speed_at(14.0) == pytest.approx(18.0 - 7.0 * (1 - 0.5**3))
    assert not tr.is_speed_up


def test_no_change_is_done_at_once() -> None:
    tr = TransitionState(10.0, 10.0, t_trig_s=5.0)
    assert tr.duration_s == 0.0
    assert tr.done(5.0)
    assert tr.speed_at(5.0) == 10.0
    assert tr.accel_at(5.0) == 0.0


def test_transition_samples_equal_the_scalar_functions_value_for_value() -> None:
    """The one-pass sampler used by Pass-at-Green gives exactly the scalar speed and acceleration, before,
    at, during and after a transition, speeding up and slowing down, and for a zero-length one."""
    from ecodrive.control.modes.transition import (
        transition_accel_mps2,
        transition_samples,
        transition_speed_mps,
    )

    taus = [-1.0, -1e-12, 0.0, 1e-9, 0.05, 0.1, 1.0, 2.5, 4.9999, 5.0, 7.3, 60.0]
    for v0, v1 in ((5.0, 15.0), (15.0, 5.0), (10.0, 10.0), (0.0, 0.3)):
        speeds, accels = transition_samples(v0, v1, taus)
        assert speeds == [transition_speed_mps(v0, v1, t) for t in taus]
        assert accels == [transition_accel_mps2(v0, v1, t) for t in taus]
