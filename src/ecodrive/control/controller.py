"""The High Level controller: a composition of rooms over the driving modes (the paper's Figures 6, 7 and 9).

Each control step :meth:`HighLevelController.step` passes the observation through:

1. :class:`~ecodrive.control.signal_trust.SignalTrust`: whether the next signal's SPaT may be used, and the SPaT
   the modes then see;
2. the road rooms, the first that applies: :class:`~ecodrive.control.mandatory.MandatoryStops` (the paper's case
   1 at every signal and STOP sign, the route's end), else Eco-Cruise along the DP profile (case 1, or a case
   without V2I), else :class:`~ecodrive.control.v2i.V2iRoom` (Pass-at-Green, Eco-Approach, Eco-Departure,
   Eco-Stop, the fallback without trusted SPaT, the Transition State back to Eco-Cruise);
3. :class:`~ecodrive.control.following.CarFollowingRoom`: ACC / CACC / Eco-CACC behind a close lead, the leader
   monitor and Lane Change (Figure 7);
4. :class:`~ecodrive.control.limits.LimitChain`: jerk limiter, readiness for an announced green that does not
   come, the map's speed limit, the red-light guard and the safety layer.

The modes are built by name from :mod:`ecodrive.control.modes.registry`; the rooms read nothing of a mode but its
:class:`~ecodrive.control.types.Decision`. A controller shares nothing mutable with another: a fleet is N
controllers. Every mode change is logged with its reason; the active mode is the trace's ``mode`` column.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ecodrive.control.cruise import CruiseRoom
from ecodrive.control.following import CarFollowing, CarFollowingRoom
from ecodrive.control.limits import (
    GreenConfirmCap,
    JerkLimiter,
    LimitChain,
    LimitedCommand,
    MapSpeedLimit,
    RedLightGuard,
    SafetyFilter,
)
from ecodrive.control.mandatory import JunctionCrossing, MandatoryStop, MandatoryStops
from ecodrive.control.modes.registry import MODES, ModeDeps, ModeSettings, build_mode
from ecodrive.control.safety import SafetyLayer, SafetyParams
from ecodrive.control.signal_trust import SignalStatus, SignalTrust, SignalTrustParams
from ecodrive.control.types import Command, ControllerParams, Mode, Observation, SpeedReference
from ecodrive.control.v2i import V2iRoom
from ecodrive.control.v2i_fallback import FallbackApproach
from ecodrive.vehicle.fuel import FuelModel
from ecodrive.vehicle.params import VehicleParams


@dataclass(frozen=True)
class ControllerConfig:
    """Which modes a case lets the controller use."""

    stop_at_all_signals: bool = False
    """The paper's case 1: the Eco-Cruise profile stops at every signal; no SPaT-based modes."""
    v2i: bool = True
    """Pass-at-Green, Eco-Approach, Eco-Departure and Eco-Stop."""
    car_following: CarFollowing | None = None
    """Car following with one fixed mode, or ``"auto"`` (Figure 7's choice by the lead's V2V and behaviour)."""
    lane_change: bool = False
    """Lane Change mode for erratic or slow leaders."""
    follow_enter_gap_m: float = 50.0
    """Car following starts when the lead is closer than this (the paper's section 4) [m]."""
    follow_exit_gap_m: float = 60.0
    """Car following ends when the lead is farther than this (hysteresis) [m]."""
    signal_trust: SignalTrustParams = field(default_factory=SignalTrustParams)
    """When SPaT is trusted, and the approach to a signal whose SPaT is not."""


@dataclass
class ModeLogEntry:
    """One logged mode change."""

    t_s: float
    s_m: float
    from_mode: str
    to_mode: str
    reason: str


class HighLevelController:
    """The High Level controller of one vehicle (module docstring).

    Built from its Eco-Cruise ``reference`` (the DP profile of its route), the shared ``params``, its ``vehicle``,
    the ``fuel_model`` its modes price fuel with, the case's ``config``, the ``stops`` it makes itself (case 1's
    signals and STOP signs, the route's end) and the modes' ``settings``.
    """

    def __init__(
        self,
        reference: SpeedReference,
        params: ControllerParams,
        vehicle: VehicleParams,
        fuel_model: FuelModel,
        config: ControllerConfig | None = None,
        stops: tuple[MandatoryStop, ...] = (),
        settings: ModeSettings | None = None,
        safety: SafetyParams | None = None,
    ) -> None:
        self.reference = reference
        self.params = params
        self.vehicle = vehicle
        self.fuel_model = fuel_model
        self.config = config if config is not None else ControllerConfig()
        # one time weight: the modes that price time use ControllerParams' (the scenario's, as the DP)
        self.settings = (settings or ModeSettings()).with_time_weight(params.time_weight_g_per_s)
        cfg, s = self.config, self.settings
        deps = ModeDeps(params, vehicle, reference, fuel_model, s)
        self.modes: dict[str, Mode] = {name: build_mode(name, deps) for name in MODES}
        """Every mode of this controller by registry name (its own instances)."""
        crossing = JunctionCrossing()
        self.mandatory = MandatoryStops(stops, params, reference, crossing)
        self.cruise = CruiseRoom(
            reference, self.modes["eco-cruise"], self.modes["transition"], self.mandatory.horizon_m
        )
        zone = s.eco_approach.stopped_zone_m
        fallback = FallbackApproach(params, cfg.signal_trust, zone)
        self.v2i = V2iRoom(
            params, reference, self.modes, self.cruise, crossing, fallback, zone, s.eco_stop.stopped_zone_m
        )
        self.crossing = crossing
        self.following = CarFollowingRoom(
            reference,
            self.modes,
            cfg.car_following,
            cfg.lane_change,
            cfg.follow_enter_gap_m,
            cfg.follow_exit_gap_m,
            s.cacc.max_v2v_age_s,
        )
        self.signal_trust = SignalTrust(cfg.signal_trust, params.spat_range_m, params.control_period_s)
        self._safety = SafetyFilter(SafetyLayer(params, vehicle, safety))
        self.limits = LimitChain(
            [
                JerkLimiter(params),
                GreenConfirmCap(params, cfg.signal_trust),
                MapSpeedLimit(params, reference),
                RedLightGuard(params, cfg.signal_trust),
                self._safety,
            ]
        )
        self.log: list[ModeLogEntry] = []
        self.reset()

    @property
    def safety_log(self) -> list[dict[str, float | str]]:
        """Every safety override of the run: time, position, cause, commanded acceleration."""
        return self._safety.log

    def reset(self) -> None:
        """Start a new run."""
        self.signal_trust.reset()
        self.mandatory.reset()
        self.cruise.reset()
        self.v2i.reset()
        self.following.reset()
        self.limits.reset()
        self.crossing.reset()
        self._mode = "start"
        self.log.clear()

    @property
    def mode(self) -> str:
        """The active mode."""
        return self._mode

    def _set_mode(self, obs: Observation, mode: str, reason: str) -> None:
        if mode != self._mode:
            self.log.append(ModeLogEntry(obs.t_s, obs.s_m, self._mode, mode, reason))
            self._mode = mode

    def step(self, obs: Observation) -> Command:
        """The command for this control step."""
        obs, status = self.signal_trust.assess(obs)
        road = self.mandatory.propose(obs, self.cruise)
        if road is None:
            if self.config.stop_at_all_signals or not self.config.v2i:
                cross = self.crossing.crossing(obs)
                road = self.cruise.propose(obs, "following the DP profile")
                road.cross_junction = cross
            else:
                road = self.v2i.propose(obs, status)
        prop, lane_change = self.following.propose(obs, road)
        cmd = self.limits.apply(obs, LimitedCommand(prop.accel_mps2, prop.reason, prop.emergency, status))
        self._set_mode(obs, prop.mode, cmd.reason)
        return Command(
            accel_mps2=cmd.accel_mps2,
            mode=self._mode,
            lane_change=lane_change,
            cross_junction=prop.cross_junction,
            reason=cmd.reason,
            v_ref_mps=prop.v_ref_mps,
            safety_override=cmd.safety_override,
            spat_untrusted=_untrusted(status),
        )


def _untrusted(status: SignalStatus | None) -> bool:
    return status is not None and not status.trusted
