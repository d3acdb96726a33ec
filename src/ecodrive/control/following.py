"""The car-following room (the paper's Figure 7): the choice among ACC, CACC and Eco-CACC behind a close lead,
the leader monitor's verdict, and the Lane Change mode for an erratic or slow lead.

The command is the lower of the road rooms' (Eco-Cruise, V2I, mandatory stops) and car following's
accelerations, so the ego follows a lead and stops behind it at a red light, and no V2I plan pushes it closer than
car following allows.
"""

from __future__ import annotations

import math
from typing import Literal

from ecodrive.control.modes.cacc import v2v_accel_mps2
from ecodrive.control.proposal import Proposal
from ecodrive.control.types import LeadVerdict, Mode, ModeContext, Observation, SpeedReference

CarFollowing = Literal["acc", "cacc", "eco-cacc", "auto"]
"""Car following with one fixed mode, or ``"auto"`` (Figure 7's choice by the lead's V2V and behaviour)."""

CLOSING_BRAKE_ONSET_MPS2 = 1.0
"""Car following also brakes at the constant deceleration that matches a slower lead's speed at the standstill
gap once that deceleration exceeds this: a kinematic guard for approaching a queue, which the linear spacing laws
answer late (they would then need the safety layer) [m/s^2]."""
CLOSING_STANDSTILL_GAP_M = 4.0
"""Gap the kinematic guard aims to keep when it matches the lead's speed [m]."""
CLOSING_MIN_ROOM_M = 0.1
"""Smallest room the kinematic guard divides by [m]."""
CF_LABEL_MARGIN_MPS2 = 0.3
"""Car following is the active mode when its acceleration is within this of the road mode's (or below) [m/s^2]."""
ROAD_LABELS_YIELDING_TO_LANE_CHANGE = frozenset({"eco-cruise", "speed-up", "speed-down"})
"""Road labels that a lane change under way replaces in the trace even when it does not bind."""


def closing_brake_mps2(speed_mps: float, lead_speed_mps: float, gap_m: float) -> float:
    """Constant acceleration that brings the ego to the lead's speed with ``CLOSING_STANDSTILL_GAP_M`` left
    (0 when not closing) [m/s^2]."""
    if speed_mps <= lead_speed_mps:
        return 0.0
    room = max(gap_m - CLOSING_STANDSTILL_GAP_M, CLOSING_MIN_ROOM_M)
    return -(speed_mps**2 - lead_speed_mps**2) / (2.0 * room)


class CarFollowingRoom:
    """Car following and lane change over the road rooms' proposal (module docstring)."""

    def __init__(
        self,
        reference: SpeedReference,
        modes: dict[str, Mode],
        car_following: CarFollowing | None,
        lane_change: bool,
        follow_enter_gap_m: float,
        follow_exit_gap_m: float,
        max_v2v_age_s: float,
    ) -> None:
        self.reference = reference
        self.followers = {name: modes[name] for name in ("acc", "cacc", "eco-cacc")}
        self.monitor = modes["leader-monitor"]
        self.lane_mode = modes["lane-change"]
        self.car_following = car_following
        self.lane_change = lane_change
        self.follow_enter_gap_m = follow_enter_gap_m
        self.follow_exit_gap_m = follow_exit_gap_m
        self.max_v2v_age_s = max_v2v_age_s
        """A V2V acceleration older than this makes Figure 7's choice fall back on ACC (CACC's own limit) [s]."""
        self.reset()

    def reset(self) -> None:
        """No lead followed, no verdict, no lane change."""
        for mode in (*self.followers.values(), self.monitor, self.lane_mode):
            mode.reset()
        self._verdict = LeadVerdict.NORMAL
        self._following = False
        self._mode_name: str | None = None

    def _choose(self, obs: Observation) -> Mode | None:
        cf, lead = self.car_following, obs.lead
        if cf is None or lead is None:
            self._following = False
            return None
        limit = self.follow_exit_gap_m if self._following else self.follow_enter_gap_m
        if lead.gap_m > limit:
            self._following = False
            return None
        self._following = True
        if cf != "auto":
            return self.followers[cf]
        if v2v_accel_mps2(lead, self.max_v2v_age_s) is None:
            return self.followers["acc"]  # no V2V acceleration, or one too old to use: ACC
        return self.followers["eco-cacc" if self._verdict is LeadVerdict.ERRATIC else "cacc"]

    def _follow(self, obs: Observation) -> Proposal | None:
        mode = self._choose(obs)
        if mode is None:
            return None
        if mode.name != self._mode_name:
            mode.reset()
            self._mode_name = mode.name
        rec = mode.decide(obs)
        assert obs.lead is not None
        return Proposal(
            rec.accel_mps2, mode.name, f"lead {obs.lead.id} at {obs.lead.gap_m:.1f} m ({rec.reason})"
        )

    def propose(self, obs: Observation, road: Proposal) -> tuple[Proposal, int]:
        """The road proposal with car following and lane change applied, and the lane change requested."""
        if self.car_following is not None and obs.lead is not None:
            v_ref = road.v_ref_mps
            ctx = ModeContext(reference_speed_mps=None if math.isnan(v_ref) else v_ref)
            verdict = self.monitor.decide(obs, ctx).lead_verdict
            self._verdict = verdict if verdict is not None else LeadVerdict.NORMAL
        a, mode, reason = road.accel_mps2, road.mode, road.reason
        lane_change = 0
        if self.lane_change:
            ctx = ModeContext(
                reference_speed_mps=float(self.reference.speed_at(obs.s_m)), lead_verdict=self._verdict
            )
            lc = self.lane_mode.decide(obs, ctx)
            if lc.applies:
                lane_change = lc.lane_change
                if lc.accel_mps2 < a:
                    a, mode, reason = lc.accel_mps2, "lane-change", lc.reason
                elif mode in ROAD_LABELS_YIELDING_TO_LANE_CHANGE:
                    mode, reason = "lane-change", lc.reason
        cf = self._follow(obs)
        if cf is not None and cf.accel_mps2 < a + CF_LABEL_MARGIN_MPS2:
            # car following owns the mode while it binds or nearly binds (no label chattering between two
            # almost equal commands); the command is the lower of the two
            a, mode, reason = min(a, cf.accel_mps2), cf.mode, cf.reason
        if cf is not None and obs.lead is not None:
            a_kin = closing_brake_mps2(obs.speed_mps, obs.lead.speed_mps, obs.lead.gap_m)
            if a_kin < -CLOSING_BRAKE_ONSET_MPS2 and a_kin < a:
                a, mode, reason = a_kin, cf.mode, f"braking behind slower lead {obs.lead.id}"
        out = Proposal(a, mode, reason, road.v_ref_mps, road.cross_junction, road.emergency)
        return out, lane_change
