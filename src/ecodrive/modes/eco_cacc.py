"""Eco-CACC: CACC that absorbs the lead's high-frequency speed perturbations instead of copying them.

The paper's Eco-CACC "was modeled with a filter to attenuate the acceleration of the lead vehicle" (sec. 5)
and follows an erratic leader "without responding to its high frequency accelerations". Two changes to the
CACC law ``a = k_gap e + k_speed (v_lead - v) + k_ff a_lead`` do that:

- the feed-forward uses the lead's V2V acceleration through a low-pass Butterworth filter (cut-off
  ``cutoff_hz``);
- a spacing band: the feedback ``k_gap e + k_speed dv = k_gap (e + T dv)``, with ``T = k_speed / k_gap``, acts
  on the gap error predicted ``T`` seconds ahead; Eco-CACC applies it through a dead zone of half-width
  ``band`` on that predicted error, i.e. ``k_gap dz(e + T dv, band)`` with ``dz(x, b) = sign(x) max(|x| - b,
  0)``.

While the predicted gap stays within ``band`` of the desired gap the ego only follows the lead's filtered
(slow) acceleration and otherwise holds its speed; beyond the band it is regulated as in CACC, continuously at
the band's edge. A perturbation of amplitude A [m/s] at angular frequency w moves the gap by A / w, so the
predicted error swings by A sqrt(1 / w^2 + T^2): 2.3 m for +-1.5 m/s at 0.2 Hz, inside the 2.5 m band at 20
m/s. A sustained braking of the lead leaves the band within about a second (once dv reaches band / T), so the
ego brakes nearly as early as CACC.

Filtering must not slow the reaction to a real stop: when the raw time to collision (gap over closing speed)
falls below ``guard_ttc_s``, the plain CACC law takes over whenever it brakes harder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ecodrive.control.observation import LeadVehicle, Observation
from ecodrive.modes.base import ControllerParams, SpeedReference
from ecodrive.modes.cacc import CaccMode, CaccParams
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


def dead_zone(x: float, band: float) -> float:
    """sign(x) max(|x| - band, 0): zero inside the band, continuous at its edges."""
    if x > band:
        return x - band
    if x < -band:
        return x + band
    return 0.0


@dataclass(frozen=True)
class EcoCaccParams:
    """Eco-CACC: the CACC it builds on, the lead-acceleration filter and the spacing band."""

    cacc: CaccParams = field(default_factory=lambda: CaccParams(time_gap_s=1.1))
    """Gains and V2V fallback as CACC, at the top of the CACC time-gap range (1.1 s): the filtered
    feed-forward lags a sustained braking by 1 / (2 pi f_c) = 1.6 s, and behind a lead braking at the comfort
    limit the lost gap cannot be won back within that limit; the extra 0.2 s pays for it (with 0.9 s the
    safety layer has to brake harder at the end of a -2 m/s^2 stop from 20 m/s)."""
    cutoff_hz: float = 0.1
    """Cut-off of the lead-acceleration filter: the oscillations of an erratic lead have periods of 2-10 s
    (0.1-0.5 Hz); slower changes pass. First order: -3 dB at 0.1 Hz, a 0.2 Hz perturbation x0.45, 0.5 Hz x0.2
    [Hz]."""
    filter_order: int = 1
    """Order of the Butterworth filter (1 or 2). Order 2 attenuates more above the cut-off but lags a
    sustained change by sqrt(2) / (2 pi f_c) = 2.25 s instead of 1.6 s [-]."""
    band_standstill_m: float = 0.5
    """Half-width of the spacing band at standstill: 0.5 m keeps the stopped gap (d0 = 3 m) above the safety
    layer's 2 m margin [m]."""
    band_time_gap_s: float = 0.1
    """Growth of the band's half-width with speed: 0.5 m + 0.1 s x 20 m/s = 2.5 m at 20 m/s, just enough for a
    +-1.5 m/s perturbation at 0.2 Hz (predicted-gap swing 2.3 m) [s]."""
    guard_ttc_s: float = 4.0
    """Below this raw time to collision the plain CACC law takes over when it brakes harder: 4 s is the usual
    critical-TTC threshold of collision warning studies (van der Horst & Hogema 1993) [s]."""

    def __post_init__(self) -> None:
        if self.filter_order not in (1, 2):
            raise ValueError(f"filter_order must be 1 or 2, got {self.filter_order!r}")
        if not self.cutoff_hz > 0:
            raise ValueError(f"cutoff_hz must be positive, got {self.cutoff_hz!r}")
        for name in ("band_standstill_m", "band_time_gap_s", "guard_ttc_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


class EcoCaccMode(CaccMode):
    """CACC with a low-pass-filtered feed-forward and a spacing band (same fallback to ACC without V2V)."""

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
        self._accel_filter = LowPassFilter(
            self.eco.cutoff_hz, controller.control_period_s, self.eco.filter_order
        )
        self._prev_lead: tuple[float, float] | None = None

    def reset(self) -> None:
        """Forget the lead, its filter and the cooperation weight."""
        super().reset()
        self._accel_filter.initialised = False
        self._prev_lead = None

    def _new_lead(self, obs: Observation, lead: LeadVehicle) -> None:
        self._accel_filter.reset(lead.accel_mps2 if lead.accel_mps2 is not None else 0.0)
        self._prev_lead = None

    def band_m(self, speed_mps: float) -> float:
        """Half-width of the spacing band at a speed [m]."""
        return self.eco.band_standstill_m + self.eco.band_time_gap_s * max(0.0, speed_mps)

    @property
    def filtered_lead_accel_mps2(self) -> float:
        """The lead's acceleration after the low-pass filter [m/s^2]."""
        return self._accel_filter.value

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
        _, _, k_gap, *_ = self.blended()
        feedback = self.feedback_accel_mps2(obs, lead)
        eco = dead_zone(feedback, k_gap * self.band_m(obs.speed_mps))
        eco += self.feedforward_accel_mps2(None if a_lead_mps2 is None else a_filtered)
        closing_mps = obs.speed_mps - lead.speed_mps
        if closing_mps > 0.0 and lead.gap_m < self.eco.guard_ttc_s * closing_mps:
            return min(eco, feedback + self.feedforward_accel_mps2(a_lead_mps2))
        return eco
