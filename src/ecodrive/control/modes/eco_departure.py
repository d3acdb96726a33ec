"""Eco-Departure: after a stop (at green, or after the STOP sign wait), a smooth, fuel-economic acceleration
back to the Eco-Cruise speed.

The paper solved the departure by DP. Here it is a jerk-limited S-curve (:func:`~ecodrive.control.modes.profiles.
speed_change`) whose peak acceleration is chosen among a few fractions of the comfort limit by the fuel model
plus the time weight, all candidates priced over the same distance (the slowest one's acceleration distance;
the others hold the target speed for the rest). The tests compare the chosen profile with a distance-based DP
optimum of the same manoeuvre.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ecodrive.control.modes.profiles import JerkProfile, speed_change
from ecodrive.control.modes.tracking import PlanTracker, TrackingParams, profile_cost_g
from ecodrive.control.modes.v2i_common import accel_limit_mps2
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    ModeContext,
    Observation,
    SpeedReference,
)
from ecodrive.defaults import DEFAULT_TIME_WEIGHT_G_PER_S
from ecodrive.vehicle.fuel import DEFAULT_FUEL_MODEL, FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams


@dataclass(frozen=True)
class EcoDepartureParams:
    """Candidates and cost of Eco-Departure."""

    peak_accel_fractions: tuple[float, ...] = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    """Peak accelerations evaluated, as fractions of the comfort (or powertrain) acceleration limit [-]."""
    time_weight_g_per_s: float = DEFAULT_TIME_WEIGHT_G_PER_S
    """Price of time in the cost: the Eco-Cruise DP's default, so the modes and the DP trade fuel against time
    alike (pass the scenario's value when it differs) [g/s]."""
    min_target_speed_mps: float = 1.0
    """Lowest target speed (a reference of zero would never depart) [m/s]."""
    cost_dt_s: float = 0.1
    """Time step of the fuel integration in the candidate cost [s]."""
    tracking: TrackingParams = field(default_factory=TrackingParams)
    """Following of the plan and re-planning thresholds."""


@dataclass(frozen=True)
class DeparturePlan:
    """The chosen departure."""

    peak_accel_mps2: float
    """Peak acceleration of the S-curve [m/s^2]."""
    target_speed_mps: float
    """Speed reached at the end [m/s]."""
    profile: JerkProfile
    """Profile from now (t = 0, s = 0), holding the target speed after the change."""
    horizon_m: float
    """Common distance over which the candidates were priced [m]."""
    fuel_g: float
    """Fuel over the horizon [g]."""
    cost_g: float
    """Fuel plus the time weight times the time over the horizon [g]."""


def departure_candidates(
    speed_mps: float,
    accel_mps2: float,
    target_mps: float,
    params: ControllerParams,
    dep: EcoDepartureParams,
    fuel_model: FuelModel,
    *,
    accel_max_mps2: float | None = None,
    grade_rad: float = 0.0,
    horizon_m: float | None = None,
) -> list[DeparturePlan]:
    """Every candidate S-curve to ``target_mps``, priced over a common distance (by default the longest
    acceleration distance of the candidates)."""
    a_lim = params.comfort_accel_mps2 if accel_max_mps2 is None else accel_max_mps2
    j = params.jerk_limit_mps3
    profs = [
        (f * a_lim, speed_change(speed_mps, accel_mps2, target_mps, f * a_lim, params.comfort_decel_mps2, j))
        for f in dep.peak_accel_fractions
    ]
    if horizon_m is None:
        horizon_m = max(p.end_distance_m for _, p in profs)
    out = []
    for a_p, prof in profs:
        t_end = prof.time_at_distance(horizon_m)
        fuel, cost = profile_cost_g(
            prof, fuel_model, t_end, dep.time_weight_g_per_s, grade_rad, dep.cost_dt_s
        )
        out.append(DeparturePlan(a_p, target_mps, prof, horizon_m, fuel, cost))
    return out


def plan_departure(
    speed_mps: float,
    accel_mps2: float,
    target_mps: float,
    params: ControllerParams,
    dep: EcoDepartureParams,
    fuel_model: FuelModel,
    *,
    accel_max_mps2: float | None = None,
    grade_rad: float = 0.0,
    horizon_m: float | None = None,
) -> DeparturePlan:
    """The cheapest candidate departure (fuel plus time weight over the common distance)."""
    cands = departure_candidates(
        speed_mps,
        accel_mps2,
        target_mps,
        params,
        dep,
        fuel_model,
        accel_max_mps2=accel_max_mps2,
        grade_rad=grade_rad,
        horizon_m=horizon_m,
    )
    return min(cands, key=lambda c: c.cost_g)


class EcoDeparture:
    """The Eco-Departure mode: plans on its first update (after :meth:`reset` or once a departure is finished
    and the ego stands still again) and follows the plan to the Eco-Cruise speed."""

    name = "eco-departure"

    def __init__(
        self,
        params: ControllerParams,
        vehicle: VehicleParams,
        reference: SpeedReference | None = None,
        departure: EcoDepartureParams | None = None,
        fuel_model: FuelModel | None = None,
    ) -> None:
        self.params = params
        self.vehicle = vehicle
        self.reference = reference
        self.dep = departure or EcoDepartureParams()
        self.fuel_model = fuel_model or get_fuel_model(DEFAULT_FUEL_MODEL, vehicle)
        self.reset()

    def reset(self) -> None:
        """Forget the plan."""
        self._plan: DeparturePlan | None = None
        self._tracker: PlanTracker | None = None
        self.plans_made = 0
        """Plans made since the last reset (a measure of re-planning)."""

    @property
    def plan(self) -> DeparturePlan | None:
        """The departure being followed, if any."""
        return self._plan

    def _finished(self, t_s: float) -> bool:
        """Whether the planned departure has reached its target speed by ``t_s`` (``Decision.finished``)."""
        tr = self._tracker
        return tr is not None and t_s - tr.t0_s >= tr.profile.duration_s

    def target_speed_mps(self, obs: Observation, ahead_m: float = 0.0) -> float:
        """The speed to depart to: the reference (Eco-Cruise) speed ``ahead_m`` ahead, never above the limit
        [m/s]."""
        v = obs.speed_limit_mps
        if self.reference is not None:
            v = min(v, float(self.reference.speed_at(obs.s_m + ahead_m)))
        return max(v, self.dep.min_target_speed_mps)

    def _plan_now(self, obs: Observation) -> None:
        a_up = accel_limit_mps2(self.params, self.vehicle, obs.speed_limit_mps, obs.grade_rad)
        target = self.target_speed_mps(obs)
        plan = plan_departure(
            obs.speed_mps,
            obs.accel_mps2,
            target,
            self.params,
            self.dep,
            self.fuel_model,
            accel_max_mps2=a_up,
            grade_rad=obs.grade_rad,
        )
        # the reference where the acceleration ends (it may differ from the one at the start)
        target2 = self.target_speed_mps(obs, plan.profile.end_distance_m)
        if abs(target2 - target) > 0.05:
            plan = plan_departure(
                obs.speed_mps,
                obs.accel_mps2,
                target2,
                self.params,
                self.dep,
                self.fuel_model,
                accel_max_mps2=a_up,
                grade_rad=obs.grade_rad,
            )
        self._plan = plan
        self._tracker = PlanTracker(plan.profile, obs.t_s, obs.s_m)
        self.plans_made += 1

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Follow the departure, planning it when needed."""
        tr = self._tracker
        restarted = tr is not None and self._finished(obs.t_s) and obs.speed_mps < self.params.stop_speed_mps
        if tr is None or restarted or not tr.on_track(obs.t_s, obs.s_m, obs.speed_mps, self.dep.tracking):
            self._plan_now(obs)
        assert self._tracker is not None and self._plan is not None
        v, a = self._tracker.command(
            obs.t_s, obs.s_m, obs.speed_mps, self.params.control_period_s, self.dep.tracking
        )
        a = min(max(a, -self.params.comfort_decel_mps2), self.params.comfort_accel_mps2)
        p = self._plan
        if self._finished(obs.t_s):
            return Decision(
                accel_mps2=a,
                speed_mps=v,
                finished=True,
                reason=f"departure done at {p.target_speed_mps:.1f} m/s",
            )
        return Decision(
            accel_mps2=a,
            speed_mps=v,
            reason=f"departing to {p.target_speed_mps:.1f} m/s, peak {p.peak_accel_mps2:.2f} m/s^2",
        )
