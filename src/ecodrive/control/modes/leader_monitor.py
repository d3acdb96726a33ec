"""Leader monitor: is the vehicle ahead an erratic driver, or too slow? (the triggers of Eco-CACC and Lane
Change).

Erratic: the RMS, over a sliding window, of the fast part of the lead's acceleration (the acceleration minus
its first-order low-pass at ``fast_cutoff_hz``, i.e. what Eco-CACC's filter removes) exceeds a threshold, with
hysteresis. Removing the slow part first means that a lead braking steadily to a stop, or accelerating away
from one, is not erratic; only fluctuation counts. The acceleration comes from V2V when the message is fresh,
else from the finite difference of the sensed lead speed.

Slow: the lead, close enough to constrain the ego, drives well below the reference speed (Eco-Cruise or the
limit) without interruption for a while.

The monitor is a pure stateful object: :meth:`LeaderMonitor.update` once per control step, read the result.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from ecodrive.control.modes.eco_cacc import LowPassFilter
from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    LeadVerdict,
    ModeContext,
    Observation,
)


@dataclass(frozen=True)
class LeaderMonitorParams:
    """Thresholds of the erratic and slow-leader tests."""

    window_s: float = 10.0
    """Sliding window of the RMS: two to five periods of the 0.2-0.5 Hz oscillations that mark an erratic
    driver [s]."""
    fast_cutoff_hz: float = 0.1
    """The acceleration's slow part (removed before the RMS) is its first-order low-pass at this cut-off: the
    same 0.1 Hz as Eco-CACC's filter [Hz]."""
    erratic_accel_rms_mps2: float = 1.0
    """Erratic above this RMS of the fast acceleration: a +-1.6 m/s^2 oscillation at 0.2 Hz (a +-1.3 m/s speed
    swing every 5 s) reaches it; calm following fluctuates by a few tenths of m/s^2; a stop-and-go lead
    switching between -2, 0 and +1.5 m/s^2 stays near 0.6 [m/s^2]."""
    calm_accel_rms_mps2: float = 0.6
    """Hysteresis: an erratic lead counts as calm again below this [m/s^2]."""
    min_samples_fraction: float = 0.8
    """Fraction of the window that must be observed (same lead) before the lead can be judged erratic [-]."""
    slow_speed_fraction: float = 0.8
    """Slow when the lead's speed is below this fraction of the reference speed [-]."""
    slow_min_deficit_mps: float = 3.0
    """... and at least this much below it (so a crawl at low reference speeds is not "slow") [m/s]."""
    slow_duration_s: float = 10.0
    """... continuously for this long: longer than a lead's ordinary speed adjustments [s]."""
    slow_max_gap_m: float = 50.0
    """Only a lead closer than this constrains the ego: the paper's car-following activation distance [m]."""
    max_v2v_age_s: float = 0.5
    """A V2V acceleration older than this is not used (the finite difference of the sensed speed is) [s]."""

    def __post_init__(self) -> None:
        for name in (
            "window_s",
            "fast_cutoff_hz",
            "erratic_accel_rms_mps2",
            "slow_duration_s",
            "slow_max_gap_m",
            "max_v2v_age_s",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not 0 <= self.calm_accel_rms_mps2 <= self.erratic_accel_rms_mps2:
            raise ValueError("calm_accel_rms_mps2 must be in [0, erratic_accel_rms_mps2]")
        if not 0 < self.min_samples_fraction <= 1:
            raise ValueError(f"min_samples_fraction must be in (0, 1], got {self.min_samples_fraction!r}")
        if not 0 < self.slow_speed_fraction <= 1:
            raise ValueError(f"slow_speed_fraction must be in (0, 1], got {self.slow_speed_fraction!r}")


@dataclass(frozen=True)
class LeaderAssessment:
    """The monitor's verdict at one step."""

    lead_id: str | None
    """The lead judged (None without a lead)."""
    erratic: bool
    """The lead's acceleration fluctuates beyond the threshold."""
    slow: bool
    """The lead has been well below the reference speed for ``slow_duration_s``."""
    fast_accel_rms_mps2: float
    """RMS of the fast part of the lead's acceleration over the window (nan until enough samples) [m/s^2]."""
    slow_for_s: float
    """How long the lead has been slow without interruption [s]."""


_NO_LEAD = Decision(accel_mps2=0.0, applies=False, lead_verdict=LeadVerdict.NORMAL, reason="no lead")
_ERRATIC = Decision(accel_mps2=0.0, lead_verdict=LeadVerdict.ERRATIC, reason="erratic lead")
_SLOW = Decision(accel_mps2=0.0, lead_verdict=LeadVerdict.SLOW, reason="slow lead")
_NORMAL = Decision(accel_mps2=0.0, lead_verdict=LeadVerdict.NORMAL, reason="normal lead")
"""The monitor's four decisions (immutable, shared; the numbers behind a verdict are in :meth:`assess`)."""


class LeaderMonitor:
    """Sliding-window erratic / slow-leader detector (see the module docstring)."""

    name = "leader-monitor"

    def __init__(self, controller: ControllerParams, params: LeaderMonitorParams | None = None) -> None:
        self.controller = controller
        self.params = params if params is not None else LeaderMonitorParams()
        n = max(2, round(self.params.window_s / controller.control_period_s))
        self._window_len = n
        self._fast_sq: deque[float] = deque(maxlen=n)
        """Squares of the fast acceleration over the window (the RMS sums them) [m^2/s^4]."""
        self._slow = LowPassFilter(self.params.fast_cutoff_hz, controller.control_period_s, order=1)
        self._lead_id: str | None = None
        self._prev: tuple[float, float] | None = None
        self._erratic = False
        self._slow_since_s: float | None = None
        self.last = LeaderAssessment(None, False, False, math.nan, 0.0)
        """The latest assessment."""

    def reset(self) -> None:
        """Forget every lead."""
        self._forget(None)
        self.last = LeaderAssessment(None, False, False, math.nan, 0.0)

    def _forget(self, lead_id: str | None) -> None:
        self._fast_sq.clear()
        self._slow.initialised = False
        self._lead_id = lead_id
        self._prev = None
        self._erratic = False
        self._slow_since_s = None

    def _fast_rms(self) -> float:
        n = len(self._fast_sq)
        if n < max(2, math.ceil(self.params.min_samples_fraction * self._window_len)):
            return math.nan
        return math.sqrt(sum(self._fast_sq) / n)

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """The verdict on the lead as a :class:`Decision` (``lead_verdict``; no acceleration advice): applies
        while there is a lead; ``ctx.reference_speed_mps`` is the speed a slow lead is measured against."""
        a = self.assess(obs, ctx.reference_speed_mps)
        if a.lead_id is None:
            return _NO_LEAD
        if a.erratic:
            return _ERRATIC
        return _SLOW if a.slow else _NORMAL

    def assess(self, obs: Observation, reference_speed_mps: float | None = None) -> LeaderAssessment:
        """Add this step's observation of the lead and judge it; ``reference_speed_mps`` defaults to the
        limit."""
        p = self.params
        lead = obs.lead
        if lead is None:
            self._forget(None)
            self.last = LeaderAssessment(None, False, False, math.nan, 0.0)
            return self.last
        if lead.id != self._lead_id:
            self._forget(lead.id)
        accel: float | None = None
        if lead.accel_mps2 is not None and lead.v2v_age_s <= p.max_v2v_age_s:
            accel = lead.accel_mps2
        elif self._prev is not None and obs.t_s > self._prev[0]:
            accel = (lead.speed_mps - self._prev[1]) / (obs.t_s - self._prev[0])
        self._prev = (obs.t_s, lead.speed_mps)
        if accel is not None and math.isfinite(accel):
            if not self._slow.initialised:
                self._slow.reset(accel)
            fast = accel - self._slow.update(accel)
            self._fast_sq.append(fast * fast)
        rms = self._fast_rms()
        if not math.isnan(rms):
            if rms > p.erratic_accel_rms_mps2:
                self._erratic = True
            elif rms < p.calm_accel_rms_mps2:
                self._erratic = False

        v_ref = obs.speed_limit_mps if reference_speed_mps is None else reference_speed_mps
        is_slow_now = (
            lead.gap_m <= p.slow_max_gap_m
            and lead.speed_mps < p.slow_speed_fraction * v_ref
            and v_ref - lead.speed_mps >= p.slow_min_deficit_mps
        )
        if not is_slow_now:
            self._slow_since_s = None
        elif self._slow_since_s is None:
            self._slow_since_s = obs.t_s
        slow_for = 0.0 if self._slow_since_s is None else obs.t_s - self._slow_since_s
        self.last = LeaderAssessment(lead.id, self._erratic, slow_for >= p.slow_duration_s, rms, slow_for)
        return self.last
