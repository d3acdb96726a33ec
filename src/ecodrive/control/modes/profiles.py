"""Jerk-limited speed profiles: phases of constant jerk from a start state, evaluated in closed form.

A :class:`JerkProfile` starts at time 0 and distance 0 with a speed and an acceleration, and is a sequence of
phases of constant jerk. Within a phase the acceleration is linear, the speed quadratic and the distance cubic
in time, so every quantity is exact (no integration error). After the last phase the profile holds its final
speed.

The builders make the shapes the V2I modes need:

- :func:`speed_change` - from ``(v0, a0)`` to a speed ``v1`` with zero acceleration at the end: the
  acceleration ramps at the jerk limit to a peak (at most the comfort limit), holds, and ramps back to zero
  (an "S-curve");
- :func:`cruise_then_stop` - a speed change to a cruise speed, a hold, then a stop at a given peak
  deceleration, ending at rest exactly at a given distance;
- :func:`stop_at` - the gentlest jerk-limited stop that ends exactly at a given distance.

:func:`profile_cost_g` prices a profile with a fuel model and a time weight, and :class:`PlanTracker` turns a
planned profile into a per-step acceleration command with a small feedback on the tracking error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

EPS = 1e-9
"""Numerical tolerance on durations, speeds and accelerations."""

Phase = tuple[float, float]
"""A phase of a profile: (duration [s], jerk [m/s^3])."""


@dataclass(frozen=True)
class JerkProfile:
    """A speed profile made of constant-jerk phases, from ``(t, s) = (0, 0)``; it holds its final speed
    afterwards."""

    v0_mps: float
    """Speed at the start [m/s]."""
    a0_mps2: float
    """Acceleration at the start [m/s^2]."""
    phases: tuple[Phase, ...] = ()
    """(duration [s], jerk [m/s^3]) of each phase, in order."""
    t_knots_s: tuple[float, ...] = field(init=False, repr=False)
    """Start time of each phase, then the end time [s]."""
    s_knots_m: tuple[float, ...] = field(init=False, repr=False)
    """Distance at each knot [m]."""
    v_knots_mps: tuple[float, ...] = field(init=False, repr=False)
    """Speed at each knot [m/s]."""
    a_knots_mps2: tuple[float, ...] = field(init=False, repr=False)
    """Acceleration at each knot [m/s^2]."""

    def __post_init__(self) -> None:
        t, s, v, a = [0.0], [0.0], [float(self.v0_mps)], [float(self.a0_mps2)]
        for dur, j in self.phases:
            if not (math.isfinite(dur) and dur >= 0.0 and math.isfinite(j)):
                raise ValueError(f"invalid phase (duration {dur!r} s, jerk {j!r} m/s^3)")
            s.append(s[-1] + v[-1] * dur + a[-1] * dur * dur / 2 + j * dur**3 / 6)
            v.append(v[-1] + a[-1] * dur + j * dur * dur / 2)
            a.append(a[-1] + j * dur)
            t.append(t[-1] + dur)
        object.__setattr__(self, "t_knots_s", tuple(t))
        object.__setattr__(self, "s_knots_m", tuple(s))
        object.__setattr__(self, "v_knots_mps", tuple(v))
        object.__setattr__(self, "a_knots_mps2", tuple(a))

    # ---- properties ----------------------------------------------------------------------------------------
    @property
    def duration_s(self) -> float:
        """Duration of the phases (the hold after them not counted) [s]."""
        return self.t_knots_s[-1]

    @property
    def end_speed_mps(self) -> float:
        """Speed at the end of the phases (held afterwards) [m/s]."""
        return max(self.v_knots_mps[-1], 0.0)

    @property
    def end_distance_m(self) -> float:
        """Distance at the end of the phases [m]."""
        return self.s_knots_m[-1]

    @property
    def max_abs_jerk_mps3(self) -> float:
        """Largest jerk magnitude of any phase that lasts [m/s^3]."""
        return max((abs(j) for d, j in self.phases if d > EPS), default=0.0)

    @property
    def accel_range_mps2(self) -> tuple[float, float]:
        """(lowest, highest) acceleration anywhere in the profile [m/s^2] (extremes lie at knots)."""
        return min(self.a_knots_mps2), max(self.a_knots_mps2)

    @property
    def min_speed_mps(self) -> float:
        """Lowest speed anywhere in the profile [m/s] (checked at knots and at zero-acceleration points)."""
        vals = list(self.v_knots_mps)
        for k, (dur, j) in enumerate(self.phases):
            a = self.a_knots_mps2[k]
            if j != 0.0 and 0.0 < -a / j < dur:
                tau = -a / j
                vals.append(self.v_knots_mps[k] + a * tau + j * tau * tau / 2)
        return min(vals)

    # ---- evaluation ----------------------------------------------------------------------------------------
    def _phase_index(self, t_s: float) -> int:
        t = self.t_knots_s
        lo, hi = 0, len(self.phases)
        while lo < hi:
            mid = (lo + hi) // 2
            if t[mid + 1] <= t_s:
                lo = mid + 1
            else:
                hi = mid
        return lo

    def state_at(self, t_s: float) -> tuple[float, float, float]:
        """(distance [m], speed [m/s], acceleration [m/s^2]) at time ``t_s`` after the start."""
        if t_s <= 0.0:
            return 0.0, self.v0_mps, self.a0_mps2
        k = self._phase_index(t_s)
        if k >= len(self.phases):
            v_end = self.end_speed_mps
            return self.s_knots_m[-1] + v_end * (t_s - self.t_knots_s[-1]), v_end, 0.0
        tau = t_s - self.t_knots_s[k]
        j = self.phases[k][1]
        v, a = self.v_knots_mps[k], self.a_knots_mps2[k]
        s = self.s_knots_m[k] + v * tau + a * tau * tau / 2 + j * tau**3 / 6
        return s, max(v + a * tau + j * tau * tau / 2, 0.0), a + j * tau

    def speed_at(self, t_s: float) -> float:
        """Speed at time ``t_s`` [m/s]."""
        return self.state_at(t_s)[1]

    def accel_at(self, t_s: float) -> float:
        """Acceleration at time ``t_s`` [m/s^2]."""
        return self.state_at(t_s)[2]

    def distance_at(self, t_s: float) -> float:
        """Distance travelled by time ``t_s`` [m]."""
        return self.state_at(t_s)[0]

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance [m], speed [m/s], acceleration [m/s^2]) at an array of times (vectorised)."""
        t = np.asarray(t_s, dtype=float)
        knots = np.asarray(self.t_knots_s)
        n = len(self.phases)
        k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n)
        tk = knots[k]
        s0 = np.asarray(self.s_knots_m)[k]
        v0 = np.asarray(self.v_knots_mps)[k]
        a0 = np.asarray(self.a_knots_mps2)[k]
        jerk = np.asarray([ph[1] for ph in self.phases] + [0.0])[k]
        a0 = np.where(k >= n, 0.0, a0)
        v0 = np.where(k >= n, max(self.v_knots_mps[-1], 0.0), v0)
        tau = np.maximum(t - tk, 0.0)
        s = s0 + v0 * tau + a0 * tau**2 / 2 + jerk * tau**3 / 6
        v = np.maximum(v0 + a0 * tau + jerk * tau**2 / 2, 0.0)
        return s, v, a0 + jerk * tau

    def time_at_distance(self, s_m: float) -> float:
        """First time at which the profile has covered ``s_m`` [s]; ``inf`` if it never does."""
        if s_m <= 0.0:
            return 0.0
        sk = self.s_knots_m
        for k, (dur, j) in enumerate(self.phases):
            if sk[k + 1] >= s_m and dur > 0.0:
                return self.t_knots_s[k] + _solve_cubic_time(
                    s_m - sk[k], self.v_knots_mps[k], self.a_knots_mps2[k], j, dur
                )
        v_end = self.end_speed_mps
        if v_end <= EPS:
            return math.inf
        return self.t_knots_s[-1] + (s_m - sk[-1]) / v_end

    # ---- composition ---------------------------------------------------------------------------------------
    def then(self, phases: list[Phase] | tuple[Phase, ...]) -> JerkProfile:
        """This profile followed by more phases."""
        return JerkProfile(self.v0_mps, self.a0_mps2, (*self.phases, *phases))

    def until(self, t_s: float) -> JerkProfile:
        """This profile cut at time ``t_s`` (a hold at the end speed is added if ``t_s`` is past the
        phases)."""
        out: list[Phase] = []
        left = t_s
        for dur, j in self.phases:
            if left <= 0.0:
                break
            out.append((min(dur, left), j))
            left -= dur
        if left > EPS:
            out.append((left, 0.0))
        return JerkProfile(self.v0_mps, self.a0_mps2, tuple(out))


def _solve_cubic_time(ds: float, v: float, a: float, j: float, dur: float) -> float:
    """Time in [0, dur] at which ``v t + a t^2/2 + j t^3/6 = ds`` (the left side is non-decreasing)."""

    def f(t: float) -> float:
        return v * t + a * t * t / 2 + j * t**3 / 6 - ds

    lo, hi = 0.0, dur
    t = min(max(ds / v if v > EPS else dur / 2, 0.0), dur)
    for _ in range(60):
        ft = f(t)
        if abs(ft) < 1e-10:
            return t
        if ft > 0:
            hi = t
        else:
            lo = t
        d = v + a * t + j * t * t / 2
        t_new = t - ft / d if d > EPS else (lo + hi) / 2
        t = t_new if lo < t_new < hi else (lo + hi) / 2
        if hi - lo < 1e-12:
            break
    return t


# ---- builders ----------------------------------------------------------------------------------------------
def settle_speed_mps(v0_mps: float, a0_mps2: float, jerk_mps3: float) -> float:
    """Speed reached by ramping the acceleration from ``a0`` to zero at the jerk limit [m/s]."""
    return v0_mps + a0_mps2 * abs(a0_mps2) / (2.0 * jerk_mps3)


def feasible_start_accel_mps2(v0_mps: float, a0_mps2: float, jerk_mps3: float) -> float:
    """The start acceleration a profile can use: ``a0``, unless a deceleration this low in speed would reach
    standstill before the jerk limit can bring it to zero; then the deceleration ``-sqrt(2 j v0)`` that
    reaches zero exactly at rest (the car cannot roll backwards, so its deceleration ends there anyway)."""
    if a0_mps2 < 0.0 and settle_speed_mps(v0_mps, a0_mps2, jerk_mps3) < 0.0:
        return -math.sqrt(2.0 * jerk_mps3 * max(v0_mps, 0.0))
    return a0_mps2


def speed_change_phases(
    v0_mps: float,
    a0_mps2: float,
    v1_mps: float,
    accel_max_mps2: float,
    decel_max_mps2: float,
    jerk_mps3: float,
) -> list[Phase]:
    """Phases of the time-optimal jerk-limited change from ``(v0, a0)`` to ``v1`` at zero acceleration.

    The acceleration ramps at ``jerk_mps3`` to a peak (at most ``accel_max_mps2`` up, ``decel_max_mps2``
    down), holds it and ramps back to zero. A start acceleration beyond the limit is first brought back to it.
    The phases start from :func:`feasible_start_accel_mps2` (``a0`` itself but for a deceleration near rest).
    """
    j = jerk_mps3
    a0_mps2 = feasible_start_accel_mps2(v0_mps, a0_mps2, j)
    v_settle = settle_speed_mps(v0_mps, a0_mps2, j)
    if abs(v1_mps - v_settle) < 1e-9:
        return [(abs(a0_mps2) / j, -math.copysign(j, a0_mps2))] if abs(a0_mps2) > EPS else []
    sigma = 1.0 if v1_mps > v_settle else -1.0
    a_lim = accel_max_mps2 if sigma > 0 else decel_max_mps2
    # Mirror so the change is an increase: b is the acceleration in the direction of the change.
    b0 = sigma * a0_mps2
    dv = sigma * (v1_mps - v0_mps)
    b_p = a_lim
    dv_up = (b0 + b_p) * abs(b_p - b0) / (2 * j)
    dv_down = b_p * b_p / (2 * j)
    hold = (dv - dv_up - dv_down) / b_p
    if hold < 0.0:
        if b0 > a_lim:  # a start beyond the limit always leaves a hold >= 0: only rounding gets here
            hold = 0.0
        else:
            b_p = math.sqrt(max((2 * j * dv + b0 * b0) / 2, 0.0))
            b_p = max(b_p, b0)
            hold = 0.0
    phases: list[Phase] = []
    if abs(b_p - b0) > EPS:
        phases.append((abs(b_p - b0) / j, sigma * math.copysign(j, b_p - b0)))
    if hold > EPS:
        phases.append((hold, 0.0))
    phases.append((b_p / j, -sigma * j))
    return phases


def speed_change(
    v0_mps: float,
    a0_mps2: float,
    v1_mps: float,
    accel_max_mps2: float,
    decel_max_mps2: float,
    jerk_mps3: float,
) -> JerkProfile:
    """The jerk-limited S-curve from ``(v0, a0)`` to ``v1`` (then held); see :func:`speed_change_phases`."""
    phases = speed_change_phases(v0_mps, a0_mps2, v1_mps, accel_max_mps2, decel_max_mps2, jerk_mps3)
    return JerkProfile(v0_mps, feasible_start_accel_mps2(v0_mps, a0_mps2, jerk_mps3), tuple(phases))


def stop_distance_m(v0_mps: float, a0_mps2: float, peak_decel_mps2: float, jerk_mps3: float) -> float:
    """Distance of the jerk-limited stop from ``(v0, a0)`` whose deceleration peaks at ``peak_decel_mps2``
    [m]."""
    return speed_change(v0_mps, a0_mps2, 0.0, peak_decel_mps2, peak_decel_mps2, jerk_mps3).end_distance_m


def cruise_then_stop(
    v0_mps: float,
    a0_mps2: float,
    cruise_mps: float,
    distance_m: float,
    peak_decel_mps2: float,
    accel_max_mps2: float,
    decel_max_mps2: float,
    jerk_mps3: float,
) -> JerkProfile | None:
    """Change to ``cruise_mps``, hold it, then stop with a peak deceleration ``peak_decel_mps2``, at rest
    exactly at ``distance_m``; ``None`` if the change and the stop do not fit in the distance."""
    if cruise_mps <= EPS:
        return None
    change = speed_change(v0_mps, a0_mps2, cruise_mps, accel_max_mps2, decel_max_mps2, jerk_mps3)
    stop = speed_change_phases(cruise_mps, 0.0, 0.0, peak_decel_mps2, peak_decel_mps2, jerk_mps3)
    d_stop = JerkProfile(cruise_mps, 0.0, tuple(stop)).end_distance_m
    hold_m = distance_m - change.end_distance_m - d_stop
    if hold_m < -1e-6:
        return None
    return change.then([(max(hold_m, 0.0) / cruise_mps, 0.0), *stop])


def stop_at(
    v0_mps: float,
    a0_mps2: float,
    distance_m: float,
    decel_min_mps2: float,
    decel_max_mps2: float,
    jerk_mps3: float,
    *,
    creep_mps: float = 1.0,
    accel_max_mps2: float = 1.0,
) -> JerkProfile | None:
    """The gentlest jerk-limited stop at rest exactly at ``distance_m``, with a peak deceleration in
    ``[decel_min, decel_max]``; ``None`` if even ``decel_max`` cannot stop in the distance.

    If the stop starting now at ``decel_min`` would end short of the distance, the speed is held (or, from
    near rest, raised to ``creep_mps`` with at most ``accel_max_mps2``) and the stop at ``decel_min`` comes at
    the end.
    """
    if distance_m <= EPS:
        return JerkProfile(0.0, 0.0) if v0_mps <= EPS else None
    d_hard = stop_distance_m(v0_mps, a0_mps2, decel_max_mps2, jerk_mps3)
    if d_hard > distance_m + 1e-6:
        return None
    d_soft = stop_distance_m(v0_mps, a0_mps2, decel_min_mps2, jerk_mps3)
    if d_soft >= distance_m:
        lo, hi = decel_min_mps2, decel_max_mps2  # distance decreases as the peak grows
        for _ in range(60):
            mid = (lo + hi) / 2
            if stop_distance_m(v0_mps, a0_mps2, mid, jerk_mps3) > distance_m:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-9:
                break
        return speed_change(v0_mps, a0_mps2, 0.0, hi, hi, jerk_mps3)
    cruise = max(settle_speed_mps(v0_mps, a0_mps2, jerk_mps3), creep_mps)
    plan = cruise_then_stop(
        v0_mps, a0_mps2, cruise, distance_m, decel_min_mps2, accel_max_mps2, decel_max_mps2, jerk_mps3
    )
    if plan is not None:
        return plan
    # Too close to reach the cruise speed: the highest cruise speed that fits (bisection).
    lo, hi = 0.0, cruise
    best: JerkProfile | None = None
    for _ in range(50):
        mid = (lo + hi) / 2
        cand = cruise_then_stop(
            v0_mps, a0_mps2, mid, distance_m, decel_min_mps2, accel_max_mps2, decel_max_mps2, jerk_mps3
        )
        if cand is None:
            hi = mid
        else:
            lo, best = mid, cand
    return best
