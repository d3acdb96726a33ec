"""Eco-CACC: car following that rides through the lead's speed fluctuations at its mean speed, inside a
corridor of safe gaps, instead of copying them.

The paper's Eco-CACC "was modeled with a filter to attenuate the acceleration of the lead vehicle" (sec. 5) and
follows an erratic leader "without responding to its high frequency accelerations" (sec. 3.2, V2V). Eco-CACC does it
with a spacing corridor that V2V makes safe:

- the corridor spans the gaps between CACC's (``near(v) = d0 + h v``, the CACC time gap ``h`` with V2V) and a
  loose ACC-like gap (``far(v) = d0_acc + h_far v``, ``h_far`` = 2.0 s);
- inside it the gap is not regulated: the ego tracks the lead's speed through a first-order low-pass filter
  (cut-off ``cutoff_hz``), with a weak pull towards the corridor's middle (this term acts everywhere; inside
  the corridor it is the only one)::

      a_in = k_v (lowpass(v_lead) - v) + k_c (gap - (near + far) / 2)

- at the near edge the CACC law (gap error to ``near``, relative speed, feed-forward of the lead's *filtered* V2V
  acceleration) adds its braking, at the far edge the ACC law (gap error to ``far``) adds its closing in; each
  is zero on the corridor's side of its edge, so the command is continuous::

      a = a_in + min(0, cacc(gap - near) + k_ff lowpass(a_lead)) + max(0, acc(gap - far))

  where ``cacc(e) = k_gap e + k_speed dv`` is also evaluated on the gap expected ``preview_s`` ahead (the lead
  keeping its filtered deceleration until it stops) and the lower of the two is used: a sustained braking is
  answered early.

A lead oscillating by A [m/s] at angular frequency w moves the gap by only A / w (1.2 m for +-1.5 m/s at a 5 s
period), far less than the corridor's width (0.9 s x v, 18 m at 20 m/s): the ego holds the lead's mean speed and
spends no fuel on the oscillation. A sustained braking of the lead closes the gap at the near edge within a few
seconds and the CACC law brakes from there, as early as CACC would once the predicted gap error
``gap - near + (k_speed / k_gap) dv`` turns negative. Related designs: speed tracking of the lead's average
speed inside a gap band ("PI with saturation", Stern et al. 2018, Transp. Res. C 89), and the spacing bounds of
MPC eco-following (e.g. Kamal et al. 2013, IEEE T-ITS 14(2)).

Filtering must not slow the reaction to a real stop: when the raw time to collision (gap over closing speed)
falls below ``guard_ttc_s``, the plain CACC law (raw V2V acceleration, gap error to ``near``) takes over whenever
it brakes harder (the command is continuous everywhere except at this switch). Without V2V the cooperation
weight ramps the near edge and the gains to the ACC's, as in CACC. The comfort clamp is the mode's limit: a lead
braking harder than it for long is left to the safety layer (:mod:`ecodrive.control.safety`), which brakes
later and harder from Eco-CACC's longer gaps than from CACC's (about -6.7 against -4.7 m/s^2 behind a lead
braking at -3 m/s^2 from 20 m/s, both without contact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ecodrive.control.modes.acc import desired_gap_m, follow_accel_mps2
from ecodrive.control.modes.cacc import CaccMode, CaccParams, v2v_accel_mps2
from ecodrive.control.types import ControllerParams, LeadVehicle, Observation, SpeedReference
from ecodrive.vehicle.params import VehicleParams


class LowPassFilter:
    """Discrete Butterworth low-pass of order 1 or 2 (bilinear transform pre-warped at the cut-off).

    Unit gain at DC; -3 dB at ``cutoff_hz``; above it the gain falls by 20 (order 1) or 40 (order 2) dB per
    decade.
    """

    def __init__(self, cutoff_hz: float, dt_s: float, order: int = 2) -> None:
        if order not in (1, 2):
            raise ValueError(f"order must be 1 or 2, got {order!r}")
        if not (cutoff_hz > 0 and dt_s > 0 and cutoff_hz < 0.5 / dt_s):
            raise ValueError(f"need 0 < cutoff_hz < Nyquist = {0.5 / dt_s:g} Hz, got {cutoff_hz!r}")
        k = math.tan(math.pi * cutoff_hz * dt_s)
        if order == 1:
            self._b = (k / (1 + k), k / (1 + k), 0.0)
            self._a = ((k - 1) / (k + 1), 0.0)
        else:
            norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
            b0 = k * k * norm
            self._b = (b0, 2.0 * b0, b0)
            self._a = (2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm)
        self.order = order
        self.cutoff_hz = cutoff_hz
        self.dt_s = dt_s
        self._x = (0.0, 0.0)
        self._y = (0.0, 0.0)
        self.initialised = False

    def reset(self, value: float) -> None:
        """Start in steady state at ``value`` (no start-up transient)."""
        self._x = (value, value)
        self._y = (value, value)
        self.initialised = True

    @property
    def value(self) -> float:
        """The last output."""
        return self._y[0]

    def update(self, x: float) -> float:
        """Feed one sample (one period after the previous); returns the filtered value."""
        if not self.initialised:
            self.reset(x)
            return x
        b0, b1, b2 = self._b
        a1, a2 = self._a
        y = b0 * x + b1 * self._x[0] + b2 * self._x[1] - a1 * self._y[0] - a2 * self._y[1]
        self._x = (x, self._x[0])
        self._y = (y, self._y[0])
        return y


@dataclass(frozen=True)
class EcoCaccParams:
    """Eco-CACC: the CACC it builds on, the filters and the spacing corridor."""

    cacc: CaccParams = field(default_factory=lambda: CaccParams(time_gap_s=1.1))
    """Gains, near-edge time gap and V2V fallback as CACC, at the top of the CACC time-gap range (1.1 s): the
    filtered feed-forward lags a sustained braking by 1 / (2 pi f_c) = 1.6 s, and behind a lead braking at the
    comfort limit the lost gap cannot be won back within that limit; the extra 0.2 s pays for it."""
    far_time_gap_s: float = 2.0
    """Time gap of the corridor's far edge (with ACC's standstill gap): drivers choose ACC time gaps of 1.1-2.2 s
    (Nowakowski et al. 2010); 2.0 s stays inside that range, so a gap anywhere in the corridor is one drivers
    accept, and leaves a corridor 0.9 s wide [s]."""
    cutoff_hz: float = 0.1
    """Cut-off of the low-pass filters on the lead's speed and V2V acceleration: the oscillations of an erratic
    lead have periods of 2-10 s (0.1-0.5 Hz); slower changes pass. First order: -3 dB at 0.1 Hz, a 0.2 Hz
    perturbation x0.45, 0.5 Hz x0.2 [Hz]."""
    filter_order: int = 1
    """Order of the Butterworth filter on the lead's acceleration (1 or 2). Order 2 attenuates more above the
    cut-off but lags a sustained change by sqrt(2) / (2 pi f_c) = 2.25 s instead of 1.6 s [-]."""
    speed_gain_per_s: float = 0.1
    """k_v inside the corridor, towards the lead's filtered speed: a 10 s time constant, slower than the
    oscillations it ignores and about the cut-off's (1 / (2 pi 0.1 Hz) = 1.6 s) order of magnitude slower, so
    the speed error of a lead changing speed for good is removed within about 20 s [1/s]."""
    centre_gain_per_s2: float = 0.02
    """k_c inside the corridor, towards its middle: with k_v it makes a slow, damped spacing loop (natural
    period 44 s, damping 0.35) that keeps the ego off the edges on average without reacting to oscillations
    [1/s^2]."""
    preview_s: float = 3.0
    """Preview of the near edge: the CACC law also acts on the gap expected this far ahead if the lead keeps
    its filtered deceleration and the ego its speed, so that a lead braking for good is answered within about
    a second even from the corridor's middle (a lead braking at 2 m/s^2 from 20 m/s is then followed to a stop
    without the safety layer); 3 s is the time gap plus the filter's lag, about [s]."""
    guard_ttc_s: float = 4.0
    """Below this raw time to collision the plain CACC law takes over when it brakes harder: 4 s is the usual
    critical-TTC threshold of collision warning studies (van der Horst & Hogema 1993) [s]."""

    def __post_init__(self) -> None:
        if self.filter_order not in (1, 2):
            raise ValueError(f"filter_order must be 1 or 2, got {self.filter_order!r}")
        for name in ("cutoff_hz", "far_time_gap_s", "speed_gain_per_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("centre_gain_per_s2", "guard_ttc_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.far_time_gap_s <= self.cacc.time_gap_s:
            raise ValueError(
                f"far_time_gap_s ({self.far_time_gap_s:g} s) must exceed the CACC time gap "
                f"({self.cacc.time_gap_s:g} s): the corridor would be empty"
            )


def lead_travel_m(speed_mps: float, accel_mps2: float, horizon_s: float) -> float:
    """Distance a lead covers in ``horizon_s`` at a constant acceleration, standing still once stopped [m]."""
    if accel_mps2 < 0.0 and speed_mps + accel_mps2 * horizon_s < 0.0:
        return speed_mps * speed_mps / (-2.0 * accel_mps2)
    return max(0.0, speed_mps * horizon_s + 0.5 * accel_mps2 * horizon_s * horizon_s)


class EcoCaccMode(CaccMode):
    """Eco-CACC: free inside a corridor of safe gaps (the lead's filtered speed), CACC at its near edge, ACC at
    its far edge (same fallback to ACC without V2V as CACC)."""

    name = "eco-cacc"

    def __init__(
        self,
        controller: ControllerParams,
        vehicle: VehicleParams,
        params: EcoCaccParams | None = None,
        reference: SpeedReference | None = None,
    ) -> None:
        self.eco = params if params is not None else EcoCaccParams()
        super().__init__(controller, vehicle, self.eco.cacc, reference)
        dt = controller.control_period_s
        self._accel_filter = LowPassFilter(self.eco.cutoff_hz, dt, self.eco.filter_order)
        self._speed_filter = LowPassFilter(self.eco.cutoff_hz, dt, 1)
        self._prev_lead: tuple[float, float] | None = None

    def reset(self) -> None:
        """Forget the lead, its filters and the cooperation weight."""
        super().reset()
        self._accel_filter.initialised = False
        self._speed_filter.initialised = False
        self._prev_lead = None

    def _new_lead(self, obs: Observation, lead: LeadVehicle) -> None:
        a_fresh = v2v_accel_mps2(lead, self.params.max_v2v_age_s)  # a stale message says nothing of now
        self._accel_filter.reset(a_fresh if a_fresh is not None else 0.0)
        self._speed_filter.reset(lead.speed_mps)
        self._prev_lead = None

    def _edges_m(self, speed_mps: float, time_gap_s: float, standstill_gap_m: float) -> tuple[float, float]:
        """(near, far) edges of the corridor for the blended CACC time gap and standstill gap [m]."""
        far_h = max(time_gap_s, self.eco.far_time_gap_s)
        return (
            desired_gap_m(speed_mps, time_gap_s, standstill_gap_m),
            desired_gap_m(speed_mps, far_h, self.params.acc.standstill_gap_m),
        )

    def near_gap_m(self, speed_mps: float) -> float:
        """The corridor's near edge, CACC's gap at the current cooperation weight [m]."""
        h, d0, *_ = self.blended()
        return self._edges_m(speed_mps, h, d0)[0]

    def far_gap_m(self, speed_mps: float) -> float:
        """The corridor's far edge [m]."""
        h, d0, *_ = self.blended()
        return self._edges_m(speed_mps, h, d0)[1]

    def desired_gap_m(self, speed_mps: float) -> float:
        """The gap held behind a lead at a constant speed: the corridor's middle [m]."""
        h, d0, *_ = self.blended()
        return 0.5 * sum(self._edges_m(speed_mps, h, d0))

    @property
    def filtered_lead_accel_mps2(self) -> float:
        """The lead's acceleration after the low-pass filter [m/s^2]."""
        return self._accel_filter.value

    @property
    def filtered_lead_speed_mps(self) -> float:
        """The lead's speed after the low-pass filter [m/s]."""
        return self._speed_filter.value

    def _filter_lead_accel(self, obs: Observation, lead: LeadVehicle, a_lead_mps2: float | None) -> float:
        """Feed the filter: the V2V acceleration, else the finite difference of the sensed speed (keeps its
        state meaningful through a V2V outage; only V2V values reach the feed-forward)."""
        if a_lead_mps2 is not None:
            a_in = a_lead_mps2
        elif self._prev_lead is not None and obs.t_s > self._prev_lead[0]:
            a_in = (lead.speed_mps - self._prev_lead[1]) / (obs.t_s - self._prev_lead[0])
        else:
            a_in = self._accel_filter.value if self._accel_filter.initialised else 0.0
        self._prev_lead = (obs.t_s, lead.speed_mps)
        return self._accel_filter.update(a_in)

    def _follow_accel_mps2(self, obs: Observation, lead: LeadVehicle, a_lead_mps2: float | None) -> float:
        a_filtered = self._filter_lead_accel(obs, lead, a_lead_mps2)
        if not self._speed_filter.initialised:
            self._speed_filter.reset(lead.speed_mps)
        v_lead_filtered = self._speed_filter.update(lead.speed_mps)
        h, d0, k_gap, k_speed, k_closing = self.blended()
        acc, eco = self.params.acc, self.eco
        v = obs.speed_mps
        near, far = self._edges_m(v, h, d0)
        dv = lead.speed_mps - v
        a = eco.speed_gain_per_s * (v_lead_filtered - v) + eco.centre_gain_per_s2 * (
            lead.gap_m - 0.5 * (near + far)
        )
        a_lead_used = None if a_lead_mps2 is None else a_filtered
        ff_used = self.feedforward_accel_mps2(a_lead_used)
        a_near = follow_accel_mps2(lead.gap_m - near, dv, k_gap, k_speed, k_closing)
        # the gap preview_s ahead if the lead keeps that deceleration (until it stops) and the ego its speed
        gap_ahead = (
            lead.gap_m
            + lead_travel_m(lead.speed_mps, min(0.0, a_lead_used or 0.0), eco.preview_s)
            - (v * eco.preview_s)
        )
        a_preview = follow_accel_mps2(gap_ahead - near, dv, k_gap, k_speed, k_closing)
        a += min(0.0, min(a_near, a_preview) + ff_used)
        a += max(
            0.0,
            follow_accel_mps2(
                lead.gap_m - far, dv, acc.gap_gain_per_s2, acc.speed_gain_per_s, acc.closing_speed_gain_per_s
            ),
        )
        closing_mps = -dv
        if closing_mps > 0.0 and lead.gap_m < eco.guard_ttc_s * closing_mps:
            return min(a, a_near + self.feedforward_accel_mps2(a_lead_mps2))
        return a
