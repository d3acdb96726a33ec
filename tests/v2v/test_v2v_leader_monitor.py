"""The leader monitor: erratic and slow-leader detection."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from ecodrive.control.modes.leader_monitor import LeaderAssessment, LeaderMonitor, LeaderMonitorParams
from ecodrive.control.types import LeadVehicle

from .harness import CONTROLLER, DT_S, observation, sinusoid_accel, stop_and_go_accel


def _watch(
    accel: Callable[[float], float],
    t_end_s: float,
    v2v: bool = True,
    speed0_mps: float = 20.0,
    gap_m: float = 30.0,
    monitor: LeaderMonitor | None = None,
    lead_id: str = "lead",
) -> list[LeaderAssessment]:
    """Feed the monitor a lead driving ``accel`` (speed integrated, never below zero)."""
    mon = monitor if monitor is not None else LeaderMonitor(CONTROLLER)
    v = speed0_mps
    out = []
    for k in range(round(t_end_s / DT_S)):
        a = accel(k * DT_S)
        if v + a * DT_S < 0.0:
            a = -v / DT_S
        lead = LeadVehicle(lead_id, gap_m, v, a if v2v else None, 0.1)
        out.append(mon.assess(observation(lead=lead, t_s=k * DT_S)))
        v += a * DT_S
    return out


@pytest.mark.parametrize("v2v", [True, False])
def test_oscillating_lead_is_erratic(v2v: bool) -> None:
    verdicts = _watch(sinusoid_accel(1.5, 5.0), 40.0, v2v=v2v)
    assert not any(a.erratic for a in verdicts[:50])  # the perturbation starts at 5 s
    assert all(a.erratic for a in verdicts[200:])
    assert verdicts[-1].fast_accel_rms_mps2 == pytest.approx(0.632 * 1.5 * 2 * 3.14159 / 5.0, rel=0.05)


@pytest.mark.parametrize(
    "accel",
    [lambda t: 0.0, stop_and_go_accel, sinusoid_accel(3.0, 30.0), sinusoid_accel(0.5, 5.0)],
    ids=["steady", "stop_and_go", "slow_wave", "mild_oscillation"],
)
def test_calm_leads_are_not_erratic(accel: Callable[[float], float]) -> None:
    assert not any(a.erratic for a in _watch(accel, 120.0))


def test_erratic_flag_clears_with_hysteresis_once_the_lead_calms_down() -> None:
    wobbly = sinusoid_accel(1.5, 5.0)
    verdicts = _watch(lambda t: wobbly(t) if t < 30.0 else 0.0, 60.0)
    assert verdicts[290].erratic
    assert verdicts[305].erratic  # still within the window: the flag does not drop at once
    assert not verdicts[-1].erratic


def test_a_new_lead_starts_with_a_clean_record() -> None:
    mon = LeaderMonitor(CONTROLLER)
    assert _watch(sinusoid_accel(1.5, 5.0), 30.0, monitor=mon)[-1].erratic
    fresh = _watch(lambda t: 0.0, 1.0, monitor=mon, lead_id="other")
    assert not fresh[-1].erratic and fresh[-1].lead_id == "other"


def test_slow_lead_is_flagged_after_the_duration() -> None:
    p = LeaderMonitorParams()
    verdicts = _watch(lambda t: 0.0, 15.0, speed0_mps=12.0)  # 12 m/s under a 25 m/s limit
    first_slow = next(k for k, a in enumerate(verdicts) if a.slow)
    assert first_slow * DT_S == pytest.approx(p.slow_duration_s, abs=0.15)


def test_slow_depends_on_the_reference_and_on_distance() -> None:
    mon = LeaderMonitor(CONTROLLER)
    for k in range(200):
        # Eco-Cruise asks for only 13 m/s here: a lead at 12 m/s is not holding the ego back.
        res = mon.assess(
            observation(lead=LeadVehicle("lead", 30.0, 12.0), t_s=k * DT_S), reference_speed_mps=13.0
        )
    assert not res.slow
    far = _watch(lambda t: 0.0, 15.0, speed0_mps=12.0, gap_m=120.0)
    assert not any(a.slow for a in far)


def test_no_lead_no_verdict() -> None:
    mon = LeaderMonitor(CONTROLLER)
    res = mon.assess(observation())
    assert res.lead_id is None and not res.erratic and not res.slow
