"""Pass-at-Green (PaG): pass the next traffic light in green by accelerating, keeping the speed, or
decelerating.

From the distance to the stop line, the SPaT message, the ego's speed and acceleration, the comfort limits and
the speed limit, PaG finds the cruise speeds ``v_c`` for which a jerk-limited speed change to ``v_c`` (then a
hold) brings the ego's front to the line inside a green window with margins, and picks one (paper, sections 2
and 3.2):

- the arrival time ``T(v_c)`` decreases with ``v_c``, so each green window gives an interval of speeds, found
  by bisection; the speeds lie between ``min_pass_speed_mps`` and the speed limit;
- if keeping the current speed arrives in green, PaG keeps it (the paper's "keeping its speed constant");
- otherwise it evaluates a few candidates per window with the fuel model and a time weight, over a common
  distance that includes the return to the reference speed after the line with the Transition State (eq.
  17-20), and takes the cheapest. A later, slower arrival therefore wins only if it saves more fuel than the
  time it costs;
- on yellow it passes only if it cannot stop comfortably and its rear clears the line before the yellow ends,
  with a margin.

The chosen profile is followed with a small feedback; PaG plans again when the tracking error grows or the
SPaT timing moves the planned arrival out of the green, and reports itself inactive when no pass is feasible
(the controller then uses Eco-Approach).
"""

from __future__ import annotations

from ecodrive.control.modes.pass_planning import (
    PassAtGreenParams,
    PassCandidate,
    arrival_acceptable,
    plan_pass,
)
from ecodrive.control.modes.tracking import PlanTracker
from ecodrive.control.modes.v2i_common import (
    SpeedLimitMap,
    accel_limit_mps2,
    lowest_limit_mps,
)
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    ModeContext,
    Observation,
    SpatMessage,
    SpeedReference,
)
from ecodrive.vehicle.fuel import DEFAULT_FUEL_MODEL, FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams


# ---- the mode ------------------------------------------------------------------------------------------
class PassAtGreen:
    """The Pass-at-Green mode: active while a pass in green of the nearest signal in SPaT range is
    feasible."""

    name = "pass-at-green"

    def __init__(
        self,
        params: ControllerParams,
        vehicle: VehicleParams,
        reference: SpeedReference | None = None,
        pag: PassAtGreenParams | None = None,
        fuel_model: FuelModel | None = None,
        limits: SpeedLimitMap | None = None,
    ) -> None:
        self.params = params
        self.vehicle = vehicle
        self.reference = reference
        self.pag = pag or PassAtGreenParams()
        self.fuel_model = fuel_model or get_fuel_model(DEFAULT_FUEL_MODEL, vehicle)
        self.limits = limits
        """Speed limits ahead from the map; without it, the limit at the ego holds up to the line."""
        self.reset()

    def reset(self) -> None:
        """Forget the plan, the signal and the plan count."""
        self._forget(None)
        self.plans_made = 0
        """Plans committed to since the last reset (a measure of re-planning)."""

    def _forget(self, signal_id: str | None) -> None:
        self._signal_id = signal_id
        self._plan: PassCandidate | None = None
        self._tracker: PlanTracker | None = None
        self._plan_times: tuple[float, float] | None = None
        """The plan's (front at the line, rear clear of it) [s], fixed for a plan: computed once."""
        self._d0_m = 0.0
        self._last_fail_s: float | None = None

    @property
    def plan(self) -> PassCandidate | None:
        """The pass being followed, if any."""
        return self._plan if self._tracker is not None else None

    def _inactive(self, obs: Observation, reason: str) -> Decision:
        self._plan = None
        self._tracker = None
        self._plan_times = None
        return Decision(accel_mps2=0.0, speed_mps=obs.speed_mps, applies=False, reason=reason)

    def _after_speed(self, obs: Observation, distance_m: float) -> float:
        """Speed to return to after the line: the reference there, else the current speed (at least the
        minimum pass speed), never above the limit [m/s]."""
        if self.reference is not None:
            v = float(self.reference.speed_at(obs.s_m + distance_m + 1.0))
        else:
            v = max(obs.speed_mps, self.pag.min_pass_speed_mps)
        return min(max(v, self.pag.min_pass_speed_mps), obs.speed_limit_mps)

    def _plan_ok(self, obs: Observation, msg: SpatMessage) -> bool:
        tr = self._tracker
        if tr is None or self._plan is None:
            return False
        pos = self._d0_m - msg.distance_m
        if not tr.on_track(obs.t_s, pos, obs.speed_mps, self.pag.tracking):
            return False
        times = self._plan_times
        if times is None:
            arrival = tr.t0_s + tr.profile.time_at_distance(self._d0_m)
            rear = tr.t0_s + tr.profile.time_at_distance(self._d0_m + self.vehicle.length_m)
            times = self._plan_times = (arrival, rear)
        return arrival_acceptable(times[0], times[1], msg, obs.t_s, self.pag)

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Follow the pass plan for the nearest signal, planning it when needed; inactive if no pass is
        feasible."""
        msg = obs.spat[0] if obs.spat else None
        if msg is None or msg.distance_m <= 0.0:
            self._forget(None)
            return self._inactive(obs, "no signal ahead in SPaT range")
        if msg.signal_id != self._signal_id:
            self._forget(msg.signal_id)
        if self._tracker is not None and not self._plan_ok(obs, msg):
            self._tracker = None
            self._plan_times = None
            self._last_fail_s = None
        if self._tracker is None:
            if (
                self._last_fail_s is not None
                and obs.t_s - self._last_fail_s < self.pag.recheck_period_s - 1e-9
            ):
                return self._inactive(obs, "no feasible pass")
            plan = plan_pass(
                msg.distance_m,
                obs.t_s,
                obs.speed_mps,
                obs.accel_mps2,
                lowest_limit_mps(obs, msg.distance_m, self.limits),
                msg,
                self.params,
                self.pag,
                self.fuel_model,
                self._after_speed(obs, msg.distance_m),
                vehicle_length_m=self.vehicle.length_m,
                accel_max_mps2=accel_limit_mps2(
                    self.params, self.vehicle, obs.speed_limit_mps, obs.grade_rad
                ),
                grade_rad=obs.grade_rad,
            )
            if plan is None:
                self._last_fail_s = obs.t_s
                return self._inactive(obs, "no feasible pass")
            self._last_fail_s = None
            self._plan = plan
            self.plans_made += 1
            self._tracker = PlanTracker(plan.profile, obs.t_s, 0.0)
            self._plan_times = None
            self._d0_m = msg.distance_m
        assert self._plan is not None and self._tracker is not None
        v, a = self._tracker.command(
            obs.t_s,
            self._d0_m - msg.distance_m,
            obs.speed_mps,
            self.params.control_period_s,
            self.pag.tracking,
        )
        a = min(max(a, -self.params.comfort_decel_mps2), self.params.comfort_accel_mps2)
        p = self._plan
        return Decision(
            accel_mps2=a,
            speed_mps=v,
            reason=f"{p.option} to {p.target_speed_mps:.1f} m/s, at the line at t = {p.arrival_time_s:.1f} s",
        )
