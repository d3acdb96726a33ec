"""Gap acceptance for a lane change: RSS safe distances to the leader and follower in the target lane, and the choice of the lane that gains most (the Lane Change mode's decision rule)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ecodrive.control.types import (
    Neighbour,
    Observation,
)


@dataclass(frozen=True)
class GapAcceptanceParams:
    """RSS assumptions for the target-lane gaps, and what makes a change worth it."""

    ego_response_time_s: float = 0.3
    """Response time of the automated ego (sensing, decision, brake build-up: three control periods) [s]."""
    other_response_time_s: float = 1.0
    """Response time of the new follower, a human driver: alerted drivers brake after 0.7-1.5 s (Green 2000,
    "How long does it take to stop?") [s]."""
    response_accel_mps2: float = 1.5
    """Acceleration the rear car may still apply during its response time (the comfort limit) [m/s^2]."""
    rear_brake_decel_mps2: float = 6.0
    """Braking the rear car is assumed to apply at least: a firm stop, short of the 8 m/s^2 limit [m/s^2]."""
    front_brake_decel_mps2: float = 8.0
    """Hardest braking assumed of the front car: the vehicle limit on dry asphalt (RSS worst case) [m/s^2]."""
    margin_m: float = 2.0
    """Gap left at standstill, as the safety layer's [m]."""
    lookahead_m: float = 100.0
    """A target-lane leader farther than this does not limit the speed expected there [m]."""
    min_speed_gain_mps: float = 2.0
    """A change must promise at least this much speed (unless escaping an erratic lead): lane changes cost
    fuel and disturb the target lane [m/s]."""

    def __post_init__(self) -> None:
        for name in ("rear_brake_decel_mps2", "front_brake_decel_mps2", "lookahead_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("ego_response_time_s", "other_response_time_s", "response_accel_mps2", "margin_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.min_speed_gain_mps >= 0:
            raise ValueError(f"min_speed_gain_mps must be >= 0, got {self.min_speed_gain_mps!r}")


def rss_safe_distance_m(
    rear_speed_mps: float,
    front_speed_mps: float,
    response_time_s: float,
    response_accel_mps2: float,
    rear_brake_decel_mps2: float,
    front_brake_decel_mps2: float,
    margin_m: float = 0.0,
) -> float:
    """RSS minimal safe longitudinal distance (Def. 1 of Shalev-Shwartz et al. 2017) plus a margin [m]."""
    vr = max(0.0, rear_speed_mps)
    vf = max(0.0, front_speed_mps)
    rho = response_time_s
    v_after = vr + rho * response_accel_mps2
    d = (
        vr * rho
        + 0.5 * response_accel_mps2 * rho * rho
        + v_after * v_after / (2.0 * rear_brake_decel_mps2)
        - vf * vf / (2.0 * front_brake_decel_mps2)
    )
    return max(0.0, d) + margin_m


@dataclass(frozen=True)
class GapAssessment:
    """One adjacent lane judged for a change."""

    direction: int
    """+1 left, -1 right."""
    lane_exists: bool
    """The backend reports a lane on that side."""
    safe: bool
    """The lane exists and both gaps are at least their RSS distances."""
    leader_gap_m: float
    """Gap to the target-lane leader (inf without one) [m]."""
    leader_required_gap_m: float
    """RSS distance of the ego behind that leader [m]."""
    follower_gap_m: float
    """Gap of the target-lane follower behind the ego (inf without one) [m]."""
    follower_required_gap_m: float
    """RSS distance of that follower behind the ego [m]."""
    expected_speed_mps: float
    """Speed the ego could expect in that lane [m/s]."""
    reason: str
    """Why it is (not) safe."""


@dataclass(frozen=True)
class LaneChangeDecision:
    """Whether to change lanes, and the assessment of both sides."""

    direction: int
    """+1 change left, -1 change right, 0 stay."""
    left: GapAssessment
    right: GapAssessment
    current_expected_speed_mps: float
    """Speed the ego can expect in its lane [m/s]."""
    reason: str


def _expected_speed_mps(
    v_ref: float, leader_gap_m: float | None, leader_speed_mps: float, lookahead_m: float
) -> float:
    if leader_gap_m is None or leader_gap_m > lookahead_m:
        return v_ref
    return min(v_ref, leader_speed_mps)


def assess_gap(
    obs: Observation, direction: int, params: GapAcceptanceParams, reference_speed_mps: float | None = None
) -> GapAssessment:
    """Judge the lane on one side (+1 left, -1 right) for a change now."""
    if direction not in (-1, 1):
        raise ValueError(f"direction must be +1 (left) or -1 (right), got {direction!r}")
    exists = obs.lane_change_allowed_left if direction > 0 else obs.lane_change_allowed_right
    leader: Neighbour | None = obs.left_leader if direction > 0 else obs.right_leader
    follower: Neighbour | None = obs.left_follower if direction > 0 else obs.right_follower
    v_ref = obs.speed_limit_mps if reference_speed_mps is None else reference_speed_mps
    v = obs.speed_mps
    p = params
    lead_gap, lead_req = math.inf, 0.0
    if leader is not None:
        lead_gap = leader.gap_m
        lead_req = rss_safe_distance_m(
            v,
            leader.speed_mps,
            p.ego_response_time_s,
            p.response_accel_mps2,
            p.rear_brake_decel_mps2,
            p.front_brake_decel_mps2,
            p.margin_m,
        )
    fol_gap, fol_req = math.inf, 0.0
    if follower is not None:
        fol_gap = follower.gap_m
        fol_req = rss_safe_distance_m(
            follower.speed_mps,
            v,
            p.other_response_time_s,
            p.response_accel_mps2,
            p.rear_brake_decel_mps2,
            p.front_brake_decel_mps2,
            p.margin_m,
        )
    expected = _expected_speed_mps(
        v_ref,
        None if leader is None else leader.gap_m,
        0.0 if leader is None else leader.speed_mps,
        p.lookahead_m,
    )
    side = "left" if direction > 0 else "right"
    if not exists:
        return GapAssessment(
            direction, False, False, lead_gap, lead_req, fol_gap, fol_req, expected, f"no {side} lane"
        )
    if lead_gap < lead_req:
        reason = f"{side} leader too close ({lead_gap:.1f} m < {lead_req:.1f} m)"
        return GapAssessment(direction, True, False, lead_gap, lead_req, fol_gap, fol_req, expected, reason)
    if fol_gap < fol_req:
        reason = f"{side} follower too close ({fol_gap:.1f} m < {fol_req:.1f} m)"
        return GapAssessment(direction, True, False, lead_gap, lead_req, fol_gap, fol_req, expected, reason)
    return GapAssessment(
        direction, True, True, lead_gap, lead_req, fol_gap, fol_req, expected, f"{side} gap safe"
    )


def decide_lane_change(
    obs: Observation,
    params: GapAcceptanceParams | None = None,
    reference_speed_mps: float | None = None,
    leader_erratic: bool = False,
) -> LaneChangeDecision:
    """Whether a change left or right is safe and preferable now (left wins a tie: the passing side)."""
    p = params if params is not None else GapAcceptanceParams()
    v_ref = obs.speed_limit_mps if reference_speed_mps is None else reference_speed_mps
    lead = obs.lead
    current = _expected_speed_mps(
        v_ref, None if lead is None else lead.gap_m, 0.0 if lead is None else lead.speed_mps, p.lookahead_m
    )
    left = assess_gap(obs, +1, p, v_ref)
    right = assess_gap(obs, -1, p, v_ref)
    need = 0.0 if leader_erratic else p.min_speed_gain_mps
    best: GapAssessment | None = None
    for side in (left, right):
        worth_it = side.safe and side.expected_speed_mps - current >= need - 1e-9
        if worth_it and (best is None or side.expected_speed_mps > best.expected_speed_mps + 1e-9):
            best = side
    if best is None:
        reasons = "; ".join(
            s.reason if not s.safe else f"{'left' if s.direction > 0 else 'right'} lane not faster"
            for s in (left, right)
        )
        return LaneChangeDecision(0, left, right, current, f"stay: {reasons}")
    why = "erratic lead" if leader_erratic else f"+{best.expected_speed_mps - current:.1f} m/s"
    side = "left" if best.direction > 0 else "right"
    return LaneChangeDecision(best.direction, left, right, current, f"change {side}: {why}")
