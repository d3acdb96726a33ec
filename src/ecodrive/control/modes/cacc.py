"""Cooperative ACC (CACC): ACC plus feed-forward of the lead's acceleration received over V2V, at a shorter
time gap.

Law (constant time gap, gap error ``e = gap - (d0 + h v)``)::

    a_follow = k_gap e + k_speed (v_lead - v) + k_ff a_lead

String stability: the transfer from the lead's speed to the ego's is

    G(s) = e^{-tau s} N(s) / (s^2 + e^{-tau s} ((k_gap h + k_speed) s + k_gap)),
    N(s) = k_ff e^{-theta s} s^2 + k_speed s + k_gap

with theta the age of the V2V acceleration and tau ~ half a control period (zero-order hold). Without delays
and with k_ff = 1, |G(jw)| <= 1 at every frequency for any h > 0; the delays make a full feed-forward amplify
fast accelerations slightly (|G| = 1.15 at 0.7 Hz for theta = 0.2 s), hence k_ff = 0.8, for which |G| <= 1
everywhere (a platoon damps every perturbation; cf. Ploeg et al. 2011, "Design and experimental evaluation of
cooperative adaptive cruise control", ITSC, on the delay/time-gap trade-off).

When the V2V acceleration is missing or older than ``max_v2v_age_s``, the feed-forward stops and a cooperation
weight ``w`` ramps from 1 to 0 over ``fallback_ramp_s``: time gap, standstill gap and gains move linearly from
CACC's to ACC's, so the ego drops back to the ACC's longer gap smoothly instead of braking at once; ``w``
ramps back up over ``recovery_ramp_s`` once fresh messages return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ecodrive.control.modes.acc import (
    AccParams,
    clamp_comfort,
    cruise_accel_mps2,
    desired_gap_m,
    follow_accel_mps2,
    recommendation,
    set_speed_mps,
)
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    LeadVehicle,
    ModeContext,
    Observation,
    SpeedReference,
)
from ecodrive.vehicle.params import VehicleParams


@dataclass(frozen=True)
class CaccParams:
    """CACC gains, time gap and V2V fallback."""

    time_gap_s: float = 0.9
    """Time gap h with V2V: 0.6-1.1 s in field CACC (Milanes et al. 2014, IEEE T-ITS 15(1); drivers chose
    0.6-1.1 s in Nowakowski et al. 2010); 0.9 s leaves margin for the 0.1 s channel latency [s]."""
    standstill_gap_m: float = 3.0
    """Gap d0 kept at standstill [m]."""
    gap_gain_per_s2: float = 0.45
    """k_gap on the gap error: PATH's CACC uses 0.45 on the gap error (Milanes & Shladover 2014); here on the
    acceleration, it puts the gap-error poles at omega_n = 0.67 rad/s [1/s^2]."""
    speed_gain_per_s: float = 0.6
    """k_speed on the relative speed: with k_gap h it makes the gap-error damping zeta = (k_gap h + k_speed) /
    (2 sqrt(k_gap)) ~ 0.75, so gap errors settle in ~10 s without overshooting much [1/s]."""
    closing_speed_gain_per_s: float = 0.6
    """k_speed while closer than desired and closing (the same: the CACC loop is well damped) [1/s]."""
    feedforward_gain: float = 0.8
    """k_ff on the lead's V2V acceleration. The acceleration arrives theta ~ 0.2 s late (0.1 s latency, and it
    is the lead's realised acceleration over the period before sending) and the command is held over one
    period: with k_ff = 1, |G(jw)| then peaks at 1.15 near 0.7 Hz (accelerations amplified along a platoon);
    0.8 keeps |G| <= 1 at every frequency for h = 0.9-1.1 s (see the module docstring) [-]."""
    feedforward_lag_s: float = 0.0
    """Time constant of a first-order filter on the fed-forward V2V acceleration. 0 (the default) is the paper's
    CACC, which "used the lead vehicle acceleration without filtering it" (sec. 5); set to the time gap it
    approximates the feed-forward filter 1 / (1 + h s) of the string-stable CACC of Naus et al. (2010) and
    Ploeg et al. (2011), an alternative kept for comparison (use it with ``feedforward_gain = 1``). Theirs
    filters the lead's *desired* acceleration (its controller's input); here it filters the lead's realised
    acceleration as received over V2V. Eco-CACC has its own filters and ignores it [s]."""
    cruise_gain_per_s: float = 0.4
    """k_cruise of the speed-control regime (as ACC) [1/s]."""
    max_v2v_age_s: float = 0.5
    """A V2V acceleration older than this is stale: the same five missed BSMs as the channel's timeout [s]."""
    fallback_ramp_s: float = 4.0
    """Time to move from CACC's to ACC's time gap after V2V is lost: at 20 m/s the desired gap grows by 13 m,
    about 3 m/s of relative speed, a gentle drop back [s]."""
    recovery_ramp_s: float = 4.0
    """Time to move back to CACC's time gap once V2V returns [s]."""
    acc: AccParams = field(default_factory=AccParams)
    """The ACC the CACC falls back to."""

    def __post_init__(self) -> None:
        for name in ("time_gap_s", "gap_gain_per_s2", "cruise_gain_per_s", "max_v2v_age_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in (
            "standstill_gap_m",
            "speed_gain_per_s",
            "closing_speed_gain_per_s",
            "feedforward_gain",
            "feedforward_lag_s",
            "fallback_ramp_s",
            "recovery_ramp_s",
        ):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


REENGAGE_AFTER_PERIODS = 1.5
"""A mode not called for longer than this many control periods starts afresh on its next call (per-lead filters
and the feed-forward state reset; the cooperation weight keeps ramping with the elapsed time) [-]."""


def v2v_accel_mps2(lead: LeadVehicle, max_age_s: float) -> float | None:
    """The lead's V2V acceleration if present and fresh, else ``None`` [m/s^2]."""
    if lead.accel_mps2 is None or lead.v2v_age_s > max_age_s:
        return None
    return lead.accel_mps2


class CaccMode:
    """CACC with a smooth fallback to ACC when the V2V acceleration is missing or stale."""

    name = "cacc"

    def __init__(
        self,
        controller: ControllerParams,
        vehicle: VehicleParams,
        params: CaccParams | None = None,
        reference: SpeedReference | None = None,
    ) -> None:
        self.controller = controller
        self.vehicle = vehicle
        self.params = params if params is not None else CaccParams()
        self.reference = reference
        self._weight = 1.0
        self._last_t_s: float | None = None
        self._lead_id: str | None = None
        self._grace_until_s = -math.inf
        self._ff_state: float | None = None

    @property
    def cooperation_weight(self) -> float:
        """1 = full CACC, 0 = ACC; in between while ramping [-]."""
        return self._weight

    def reset(self) -> None:
        """Forget the lead and the cooperation weight."""
        self._weight = 1.0
        self._last_t_s = None
        self._lead_id = None
        self._grace_until_s = -math.inf
        self._ff_state = None

    def _new_lead(self, obs: Observation, lead: LeadVehicle) -> None:
        """Called when the lead changes (or appears first); subclasses reset their per-lead state here."""

    def _update_weight(self, obs: Observation, lead: LeadVehicle, v2v_ok: bool) -> None:
        """Ramp the weight up with fresh V2V, down without. The weight carries over to a new lead, whose first
        message gets ``max_v2v_age_s`` to arrive before the ramp down starts; a lead without V2V is then
        joined at a gap that widens smoothly."""
        dt = (
            self.controller.control_period_s if self._last_t_s is None else max(0.0, obs.t_s - self._last_t_s)
        )
        self._last_t_s = obs.t_s
        p = self.params
        if dt > REENGAGE_AFTER_PERIODS * self.controller.control_period_s:
            # not called for a while (car following ended and began again): whatever the lead's id, its
            # filtered state is stale, so start as with a new lead
            self._lead_id = None
        if lead.id != self._lead_id:
            self._lead_id = lead.id
            self._ff_state = None
            self._grace_until_s = obs.t_s + p.max_v2v_age_s
            self._new_lead(obs, lead)
        if v2v_ok:
            self._weight = 1.0 if p.recovery_ramp_s == 0 else min(1.0, self._weight + dt / p.recovery_ramp_s)
        elif obs.t_s > self._grace_until_s:
            self._weight = 0.0 if p.fallback_ramp_s == 0 else max(0.0, self._weight - dt / p.fallback_ramp_s)

    def blended(self) -> tuple[float, float, float, float, float]:
        """(time gap [s], standstill gap [m], k_gap, k_speed, k_speed closing) at the current weight."""
        w, p, a = self._weight, self.params, self.params.acc
        return (
            a.time_gap_s + w * (p.time_gap_s - a.time_gap_s),
            a.standstill_gap_m + w * (p.standstill_gap_m - a.standstill_gap_m),
            a.gap_gain_per_s2 + w * (p.gap_gain_per_s2 - a.gap_gain_per_s2),
            a.speed_gain_per_s + w * (p.speed_gain_per_s - a.speed_gain_per_s),
            a.closing_speed_gain_per_s + w * (p.closing_speed_gain_per_s - a.closing_speed_gain_per_s),
        )

    def desired_gap_m(self, speed_mps: float) -> float:
        """The gap regulated to at a speed, at the current cooperation weight [m]."""
        h, d0, *_ = self.blended()
        return desired_gap_m(speed_mps, h, d0)

    def feedback_accel_mps2(self, obs: Observation, lead: LeadVehicle) -> float:
        """Feedback part of the law, k_gap e + k_speed (v_lead - v), at the current weight [m/s^2]."""
        _, _, k_gap, k_speed, k_closing = self.blended()
        e = lead.gap_m - self.desired_gap_m(obs.speed_mps)
        return follow_accel_mps2(e, lead.speed_mps - obs.speed_mps, k_gap, k_speed, k_closing)

    def feedforward_accel_mps2(self, a_lead_mps2: float | None) -> float:
        """Feed-forward part, w k_ff a_lead (0 without a fresh V2V acceleration) [m/s^2]."""
        return 0.0 if a_lead_mps2 is None else self._weight * self.params.feedforward_gain * a_lead_mps2

    def _lagged(self, a_lead_mps2: float | None) -> float | None:
        """The V2V acceleration through the feed-forward filter (``feedforward_lag_s``; none when 0)."""
        lag = self.params.feedforward_lag_s
        if a_lead_mps2 is None:
            self._ff_state = None
            return None
        if lag == 0.0:
            return a_lead_mps2
        if self._ff_state is None:  # a new lead, or fresh messages again (reset in _update_weight and here)
            self._ff_state = a_lead_mps2
        dt = self.controller.control_period_s
        self._ff_state += dt / (lag + dt) * (a_lead_mps2 - self._ff_state)
        return self._ff_state

    def _follow_accel_mps2(self, obs: Observation, lead: LeadVehicle, a_lead_mps2: float | None) -> float:
        """Unclamped car-following acceleration (feedback + feed-forward) [m/s^2]."""
        return self.feedback_accel_mps2(obs, lead) + self.feedforward_accel_mps2(self._lagged(a_lead_mps2))

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """min(cruise, follow), clipped to the comfort limits; inactive without a lead."""
        p = self.params
        v_set = set_speed_mps(obs, self.reference)
        a_cruise = cruise_accel_mps2(obs.speed_mps, v_set, p.cruise_gain_per_s)
        lead = obs.lead
        if lead is None:
            self._last_t_s = obs.t_s
            return recommendation(
                obs, clamp_comfort(a_cruise, self.controller), self.controller, False, "no lead"
            )
        a_lead = v2v_accel_mps2(lead, p.max_v2v_age_s)
        self._update_weight(obs, lead, a_lead is not None)
        a_follow = self._follow_accel_mps2(obs, lead, a_lead)
        if a_follow >= a_cruise:
            reason = "lead far: cruise speed"
        elif a_lead is None:
            reason = "V2V lost: ACC fallback" if self._weight < 1.0 else "V2V lost"
        else:
            reason = f"following lead ({self.name})"
        a = clamp_comfort(min(a_cruise, a_follow), self.controller)
        return recommendation(obs, a, self.controller, True, reason)
