"""Lane Change: gap acceptance on the adjacent lanes, and the mode that carries a change out at Eco-Cruise
speed.

Gap acceptance uses the safe longitudinal distance of RSS (Shalev-Shwartz, Shammah & Shashua 2017, "On a
formal model of safe and scalable self-driving cars", Def. 1): a rear car with response time ``rho`` that may
still accelerate at ``a_acc`` during it, then brakes at no less than ``b_rear``, stays behind a front car
braking at up to ``b_front`` if the gap is at least

    d_min = [v_r rho + a_acc rho^2 / 2 + (v_r + rho a_acc)^2 / (2 b_rear) - v_f^2 / (2 b_front)]_+ + margin.

It is checked twice on the target lane: ego behind the new leader (the ego's response time), and the new
follower behind the ego (a human's response time). A change is *safe* when the lane exists and both gaps hold;
it is *preferable* when the target lane lets the ego drive closer to its Eco-Cruise speed: the expected speed
there (the reference, capped by a target-lane leader within ``lookahead_m``) beats the current lane's by
``min_speed_gain_mps``, or merely matches it when the current lead is erratic.

How the controller uses it: each step the car-following room asks
``lane_mode.decide(obs, ModeContext(reference_speed_mps=v_eco, lead_verdict=verdict))`` with the leader
monitor's verdict. Idle, the mode starts a change behind an erratic or slow lead when
:func:`~ecodrive.control.modes.gap_acceptance.decide_lane_change` finds a safe, preferable lane outside an
intersection's approach zone; while changing, it tracks the change. Its ``Decision`` applies while the change is
under way and carries the direction in ``lane_change``.

``requested_lane_change`` is +1 (left) or -1 (right) while the change is under way and its gaps still hold,
and 0 once the ego is in the target lane (``state == "done"``), or when the change was abandoned (``state ==
"aborted"``: the target gap closed before the ego moved over, or ``max_duration_s`` passed); the controller
then returns to its normal modes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ecodrive.control.modes.acc import (
    AccParams,
    clamp_comfort,
    cruise_accel_mps2,
    desired_gap_m,
    follow_accel_mps2,
    recommendation,
    set_speed_mps,
)
from ecodrive.control.modes.gap_acceptance import (
    GapAcceptanceParams,
    assess_gap,
    decide_lane_change,
)
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    LeadVerdict,
    ModeContext,
    Observation,
    SpeedReference,
)
from ecodrive.vehicle.params import VehicleParams

LaneChangeState = Literal["idle", "changing", "done", "aborted"]


@dataclass(frozen=True)
class LaneChangeParams:
    """The Lane Change mode: gap acceptance while changing, speed control, and give-up time."""

    gap: GapAcceptanceParams = field(default_factory=GapAcceptanceParams)
    """Gap acceptance, re-checked every step until the ego is in the target lane."""
    follow: AccParams = field(default_factory=AccParams)
    """ACC law kept behind the current lead and the target-lane leader while changing."""
    max_duration_s: float = 10.0
    """Give up if the ego is not in the target lane by then: a lane change takes 3-8 s (Toledo & Zohar 2007)
    [s]."""
    min_distance_to_intersection_m: float = 80.0
    """No lane change is started closer than this to a signal or STOP sign: the intersection's approach zone
    [m]."""
    passed_line_m: float = 5.0
    """A STOP line counts as ahead until the front is this far past it (the junction being crossed) [m]. The
    runner's map reports a sign only until 0.5 m past its line, which then bounds this in closed loop."""

    def __post_init__(self) -> None:
        if not self.max_duration_s > 0:
            raise ValueError(f"max_duration_s must be positive, got {self.max_duration_s!r}")


_IDLE = Decision(accel_mps2=0.0, applies=False, reason="no lane change")
"""The decision while no change is under way or started (immutable, shared)."""


class LaneChangeMode:
    """Carry out a commanded lane change while returning to the Eco-Cruise speed (module docstring)."""

    name = "lane-change"

    def __init__(
        self,
        controller: ControllerParams,
        vehicle: VehicleParams,
        params: LaneChangeParams | None = None,
        reference: SpeedReference | None = None,
    ) -> None:
        self.controller = controller
        self.vehicle = vehicle
        self.params = params if params is not None else LaneChangeParams()
        self.reference = reference
        self.reset()

    def reset(self) -> None:
        """No change under way."""
        self._state: LaneChangeState = "idle"
        self._direction = 0
        self._from_lane = 0
        self._start_t_s = 0.0
        self.reason = ""
        """Why the last change ended (or is under way)."""

    @property
    def state(self) -> LaneChangeState:
        """idle, changing, done or aborted."""
        return self._state

    @property
    def requested_lane_change(self) -> int:
        """What to put in ``Command.lane_change``: the direction while changing, else 0."""
        return self._direction if self._state == "changing" else 0

    @property
    def target_lane(self) -> int:
        """Lane index the current (or last) change aims at."""
        return self._from_lane + self._direction

    def begin(self, direction: int, obs: Observation) -> None:
        """Start a change to the left (+1) or right (-1) from the ego's current lane."""
        if direction not in (-1, 1):
            raise ValueError(f"direction must be +1 (left) or -1 (right), got {direction!r}")
        self._state = "changing"
        self._direction = direction
        self._from_lane = obs.lane_index
        self._start_t_s = obs.t_s
        self.reason = f"changing {'left' if direction > 0 else 'right'}"

    def cancel(self, reason: str = "cancelled") -> None:
        """Abandon a change under way."""
        if self._state == "changing":
            self._state = "aborted"
            self.reason = reason

    def _accel_mps2(self, obs: Observation) -> float:
        """Towards the Eco-Cruise speed, no faster than the ACC law allows behind the current and target
        leaders."""
        f = self.params.follow
        v = obs.speed_mps
        a = cruise_accel_mps2(v, set_speed_mps(obs, self.reference), f.cruise_gain_per_s)
        gaps_speeds: list[tuple[float, float]] = []
        if obs.lead is not None:
            gaps_speeds.append((obs.lead.gap_m, obs.lead.speed_mps))
        if self._state == "changing" and obs.lane_index == self._from_lane:
            target = obs.left_leader if self._direction > 0 else obs.right_leader
            if target is not None:
                gaps_speeds.append((target.gap_m, target.speed_mps))
        for gap, speed in gaps_speeds:
            e = gap - desired_gap_m(v, f.time_gap_s, f.standstill_gap_m)
            a = min(
                a,
                follow_accel_mps2(
                    e, speed - v, f.gap_gain_per_s2, f.speed_gain_per_s, f.closing_speed_gain_per_s
                ),
            )
        return clamp_comfort(a, self.controller)

    def _near_intersection(self, obs: Observation) -> bool:
        d = self.params.min_distance_to_intersection_m
        if obs.spat and obs.spat[0].distance_m < d:
            return True
        sign = obs.next_stop_sign
        return sign is not None and -self.params.passed_line_m < sign.distance_m < d

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Carry on a change under way; when idle, start one behind an erratic or slow lead (``ctx.lead_verdict``)
        if a gap is acceptable, outside an intersection's approach zone, towards the lane that gains most against
        ``ctx.reference_speed_mps``. Applies while a change is under way; finished when it ended at this step."""
        if self._state == "changing":
            rec = self.track(obs)
            changing = self._state == "changing"
            return Decision(
                accel_mps2=rec.accel_mps2,
                speed_mps=rec.speed_mps,
                applies=changing,
                finished=not changing,
                lane_change=self.requested_lane_change,
                reason=rec.reason,
            )
        verdict = ctx.lead_verdict
        idle = _IDLE
        if verdict not in (LeadVerdict.ERRATIC, LeadVerdict.SLOW) or self._near_intersection(obs):
            return idle
        v_ref = ctx.reference_speed_mps if ctx.reference_speed_mps is not None else obs.speed_limit_mps
        erratic = verdict is LeadVerdict.ERRATIC
        choice = decide_lane_change(obs, self.params.gap, v_ref, leader_erratic=erratic)
        if choice.direction == 0:
            return idle
        self.begin(choice.direction, obs)
        rec = self.track(obs)
        if self._state != "changing":
            return idle
        why = "erratic" if erratic else "slow"
        return Decision(
            accel_mps2=rec.accel_mps2,
            speed_mps=rec.speed_mps,
            lane_change=self.requested_lane_change,
            reason=f"{why} leader: changing lanes ({rec.reason})",
        )

    def track(self, obs: Observation) -> Decision:
        """Advance the change (done / aborted) and recommend the speed towards Eco-Cruise."""
        if self._state == "changing":
            if obs.lane_index == self.target_lane:
                self._state, self.reason = "done", "lane change complete"
            elif obs.lane_index != self._from_lane:
                self._state, self.reason = "aborted", f"lane {obs.lane_index} is neither origin nor target"
            elif obs.t_s - self._start_t_s > self.params.max_duration_s:
                self._state, self.reason = (
                    "aborted",
                    f"not in the target lane after {self.params.max_duration_s:g} s",
                )
            else:
                gap = assess_gap(obs, self._direction, self.params.gap, set_speed_mps(obs, self.reference))
                if not gap.safe:
                    self._state, self.reason = "aborted", f"aborted: {gap.reason}"
        a = self._accel_mps2(obs)
        return recommendation(obs, a, self.controller, self._state == "changing", self.reason or self._state)
