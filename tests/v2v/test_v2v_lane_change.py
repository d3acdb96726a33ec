"""Gap acceptance on the target lane and the Lane Change mode."""

from __future__ import annotations

import pytest

from ecodrive.control.modes.gap_acceptance import (
    GapAcceptanceParams,
    assess_gap,
    decide_lane_change,
    rss_safe_distance_m,
)
from ecodrive.control.modes.lane_change import LaneChangeMode, LaneChangeParams
from ecodrive.control.types import LeadVehicle, Neighbour

from .harness import CONTROLLER, VEHICLE, observation

SLOW_LEAD = LeadVehicle("slow", 20.0, 12.0, 0.0)
"""A lead at 12 m/s, 20 m ahead: the ego (20 m/s, limit 25 m/s) is held well below its cruise speed."""


def test_accepts_an_empty_left_lane_behind_a_slow_lead() -> None:
    decision = decide_lane_change(observation(lead=SLOW_LEAD))
    assert decision.direction == +1
    assert decision.left.safe and decision.left.expected_speed_mps == 25.0
    assert not decision.right.lane_exists  # the ego is in the rightmost lane


def test_refuses_with_a_close_follower_on_the_target_lane() -> None:
    obs = observation(lead=SLOW_LEAD, left_follower=Neighbour("f", gap_m=8.0, speed_mps=22.0))
    decision = decide_lane_change(obs)
    assert decision.direction == 0
    assert not decision.left.safe and "follower too close" in decision.left.reason
    assert decision.left.follower_required_gap_m > 8.0


def test_refuses_with_a_close_leader_on_the_target_lane() -> None:
    obs = observation(lead=SLOW_LEAD, left_leader=Neighbour("l", gap_m=5.0, speed_mps=20.0))
    decision = decide_lane_change(obs)
    assert decision.direction == 0
    assert not decision.left.safe and "leader too close" in decision.left.reason


def test_accepts_distant_neighbours_that_leave_rss_gaps() -> None:
    obs = observation(
        lead=SLOW_LEAD,
        left_leader=Neighbour("l", gap_m=80.0, speed_mps=25.0),
        left_follower=Neighbour("f", gap_m=60.0, speed_mps=20.0),
    )
    assert decide_lane_change(obs).direction == +1


def test_required_gaps_follow_rss() -> None:
    p = GapAcceptanceParams()
    # A follower at 20 m/s behind the ego at 20 m/s: response 1 s at up to 1.5 m/s^2, then 6 vs 8 m/s^2
    # braking.
    d = rss_safe_distance_m(20.0, 20.0, 1.0, 1.5, 6.0, 8.0, 2.0)
    assert d == pytest.approx(20.0 + 0.75 + 21.5**2 / 12.0 - 20.0**2 / 16.0 + 2.0)
    gap = assess_gap(observation(left_follower=Neighbour("f", d - 0.1, 20.0)), +1, p)
    assert not gap.safe
    gap = assess_gap(observation(left_follower=Neighbour("f", d + 0.1, 20.0)), +1, p)
    assert gap.safe
    # A much faster car approaching from behind needs far more room than one at the ego's speed.
    fast = rss_safe_distance_m(30.0, 20.0, 1.0, 1.5, 6.0, 8.0, 2.0)
    assert fast > d + 30.0


def test_no_change_without_a_speed_gain() -> None:
    # The lead is at the ego's set speed: nothing to gain in another lane.
    obs = observation(lead=LeadVehicle("ok", 30.0, 25.0, 0.0))
    assert decide_lane_change(obs).direction == 0
    # A target lane whose leader is just as slow is not preferable either.
    obs = observation(lead=SLOW_LEAD, left_leader=Neighbour("l", 40.0, 12.5))
    assert decide_lane_change(obs).direction == 0


def test_an_erratic_lead_is_worth_leaving_without_a_speed_gain() -> None:
    obs = observation(lead=LeadVehicle("erratic", 30.0, 24.0, 1.5))
    assert decide_lane_change(obs).direction == 0
    assert decide_lane_change(obs, leader_erratic=True).direction == +1


def test_picks_the_faster_side() -> None:
    obs = observation(
        lead=SLOW_LEAD,
        lane_index=1,
        n_lanes=3,
        lane_change_allowed_right=True,
        left_leader=Neighbour("l", 40.0, 16.0),
        right_leader=Neighbour("r", 40.0, 22.0),
    )
    decision = decide_lane_change(obs)
    assert decision.direction == -1 and decision.right.expected_speed_mps == 22.0


def test_lane_change_mode_requests_then_completes() -> None:
    mode = LaneChangeMode(CONTROLLER, VEHICLE)
    obs = observation(speed_mps=15.0, lead=SLOW_LEAD)
    assert mode.requested_lane_change == 0 and mode.state == "idle"
    mode.begin(+1, obs)
    rec = mode.track(obs)
    assert rec.applies and mode.requested_lane_change == +1 and mode.state == "changing"
    # The current lead (12 m/s, 20 m ahead) still limits the ego until it has moved over.
    assert rec.accel_mps2 < 0.0
    # In the new lane, with nobody ahead, it heads back to the cruise speed at the comfort limit.
    moved = observation(speed_mps=15.0, lane_index=1, t_s=3.0)
    rec = mode.track(moved)
    assert mode.state == "done" and mode.requested_lane_change == 0 and not rec.applies
    assert rec.accel_mps2 == pytest.approx(CONTROLLER.comfort_accel_mps2)
    assert rec.speed_mps > 15.0


def test_lane_change_mode_aborts_when_the_gap_closes() -> None:
    mode = LaneChangeMode(CONTROLLER, VEHICLE)
    mode.begin(+1, observation(lead=SLOW_LEAD))
    mode.track(observation(lead=SLOW_LEAD, t_s=0.1))
    assert mode.requested_lane_change == +1
    closing = observation(lead=SLOW_LEAD, t_s=0.2, left_follower=Neighbour("f", 5.0, 25.0))
    mode.track(closing)
    assert mode.state == "aborted" and mode.requested_lane_change == 0
    assert "follower too close" in mode.reason


def test_lane_change_mode_gives_up_after_max_duration() -> None:
    mode = LaneChangeMode(CONTROLLER, VEHICLE, LaneChangeParams(max_duration_s=5.0))
    mode.begin(+1, observation())
    mode.track(observation(t_s=4.9))
    assert mode.state == "changing"
    mode.track(observation(t_s=5.1))
    assert mode.state == "aborted" and mode.requested_lane_change == 0


def test_begin_rejects_a_bad_direction() -> None:
    with pytest.raises(ValueError, match="direction"):
        LaneChangeMode(CONTROLLER, VEHICLE).begin(2, observation())


def test_decide_starts_a_change_only_behind_an_erratic_or_slow_lead_outside_the_intersection_zone() -> None:
    """The Lane Change mode's own start rule: a verdict, a free target lane, no signal or STOP sign within 80 m."""
    from ecodrive.control.types import LeadVerdict, ModeContext, SpatMessage, StopSignAhead

    free = observation(lead=SLOW_LEAD)
    for verdict, starts in (
        (LeadVerdict.NORMAL, False),
        (LeadVerdict.SLOW, True),
        (LeadVerdict.ERRATIC, True),
    ):
        mode = LaneChangeMode(CONTROLLER, VEHICLE)
        d = mode.decide(free, ModeContext(reference_speed_mps=20.0, lead_verdict=verdict))
        assert d.applies is starts and d.lane_change == (+1 if starts else 0), verdict
    near_signal = observation(lead=SLOW_LEAD, spat=(SpatMessage("tl", 60.0, "G", 30.0, 30.0),))
    near_sign = observation(lead=SLOW_LEAD, next_stop_sign=StopSignAhead("stop", 70.0))
    just_past = observation(lead=SLOW_LEAD, next_stop_sign=StopSignAhead("stop", -3.0))
    for obs in (near_signal, near_sign, just_past):
        mode = LaneChangeMode(CONTROLLER, VEHICLE)
        assert not mode.decide(
            obs, ModeContext(reference_speed_mps=20.0, lead_verdict=LeadVerdict.SLOW)
        ).applies
    far_sign = observation(lead=SLOW_LEAD, next_stop_sign=StopSignAhead("stop", 120.0))
    mode = LaneChangeMode(CONTROLLER, VEHICLE)
    assert mode.decide(far_sign, ModeContext(reference_speed_mps=20.0, lead_verdict=LeadVerdict.SLOW)).applies
