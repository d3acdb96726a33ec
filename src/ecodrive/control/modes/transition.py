"""The Transition State of the paper's eq. (17)-(20): a cubic speed change between two driving modes.

With ``dv = v_target - v_trig`` and ``tau = t - t_trig``, the speed-up of eq. (17)-(18) is

    v(tau) = v_trig + dv ((tau / (4 dv) - 1)^3 + 1),    0 <= tau <= 4 dv,

so the change lasts ``4 |dv|`` seconds (``dv`` in m/s), starts with the acceleration ``3/4`` m/s^2 and ends
with zero acceleration. After ``4 |dv|`` seconds the speed stays at the target.

Eq. (19)-(20) as printed do not give a smooth speed-down when ``v_lim,low < v_trig``. Read with the duration
``4 |dv|`` (the mirror of eq. 18), ``v_chg,dec = dv ((tau / (4 |dv|) - 1)^3 + 1)`` is negative and eq. (19)
subtracts it: the speed moves the wrong way, up to ``v_trig + |dv|``. Read literally, with ``4 (v_lim,low -
v_trig) < 0`` in the denominator, the cubic's argument never reaches zero: the speed passes ``v_lim,low``
after ``1.04 |dv|`` s still decelerating at 1.19 m/s^2 and keeps falling (to ``v_trig - 7 |dv|`` at
``4 |dv|`` s). The intended speed-down, implemented here, is the mirror image of the speed-up: the same cubic
with ``dv < 0`` and the duration ``4 |dv|``, so the speed decreases smoothly from ``v_trig`` to
``v_lim,low`` with the deceleration ``3/4`` m/s^2 at the start and zero at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ecodrive.control.types import NO_CONTEXT, Decision, ModeContext, Observation

SECONDS_PER_MPS = 4.0
"""Duration of the transition per m/s of speed change, the factor 4 of eq. (18) and (20) [s per m/s]."""


def transition_duration_s(v_trig_mps: float, v_target_mps: float) -> float:
    """Duration of the transition, ``4 |v_target - v_trig|`` [s]."""
    return SECONDS_PER_MPS * abs(v_target_mps - v_trig_mps)


def transition_speed_mps(v_trig_mps: float, v_target_mps: float, elapsed_s: float) -> float:
    """Eq. (17)-(18) for a speed-up and the intended eq. (19)-(20) for a speed-down, ``elapsed_s`` after the
    trigger [m/s]."""
    dv = v_target_mps - v_trig_mps
    duration = SECONDS_PER_MPS * abs(dv)
    if elapsed_s >= duration:
        return v_target_mps
    if elapsed_s <= 0.0:
        return v_trig_mps
    x = elapsed_s / duration - 1.0
    return v_trig_mps + dv * (x**3 + 1.0)


def transition_accel_mps2(v_trig_mps: float, v_target_mps: float, elapsed_s: float) -> float:
    """Time derivative of :func:`transition_speed_mps`: ``sign(dv) 3/4 (1 - tau / (4 |dv|))^2`` [m/s^2]."""
    dv = v_target_mps - v_trig_mps
    duration = SECONDS_PER_MPS * abs(dv)
    if elapsed_s >= duration or elapsed_s < 0.0:
        return 0.0
    x = elapsed_s / duration - 1.0
    return 3.0 * dv * x * x / duration


def transition_samples(
    v_trig_mps: float, v_target_mps: float, elapsed_s: list[float]
) -> tuple[list[float], list[float]]:
    """:func:`transition_speed_mps` and :func:`transition_accel_mps2` at many times in one pass (the same
    arithmetic, value for value): (speeds [m/s], accelerations [m/s^2])."""
    dv = v_target_mps - v_trig_mps
    duration = SECONDS_PER_MPS * abs(dv)
    speeds: list[float] = []
    accels: list[float] = []
    for tau in elapsed_s:
        if tau >= duration:
            speeds.append(v_target_mps)
            accels.append(0.0)
        elif tau <= 0.0:
            speeds.append(v_trig_mps)
            if tau < 0.0:
                accels.append(0.0)
            else:  # at the start (the duration is positive here: 0 < duration)
                x = tau / duration - 1.0
                accels.append(3.0 * dv * x * x / duration)
        else:
            x = tau / duration - 1.0
            speeds.append(v_trig_mps + dv * (x**3 + 1.0))
            accels.append(3.0 * dv * x * x / duration)
    return speeds, accels


@dataclass(frozen=True)
class TransitionState:
    """A transition triggered at ``t_trig_s`` with the ego at ``v_trig_mps``, towards ``v_target_mps``."""

    v_trig_mps: float
    """Speed when the transition started (the paper's v_trig) [m/s]."""
    v_target_mps: float
    """Speed to reach: the speed limit or Eco-Cruise speed above (v_lim) or below (v_lim,low) [m/s]."""
    t_trig_s: float
    """Time the transition started (the paper's t_trig) [s]."""

    @property
    def duration_s(self) -> float:
        """``4 |v_target - v_trig|`` [s]."""
        return transition_duration_s(self.v_trig_mps, self.v_target_mps)

    @property
    def is_speed_up(self) -> bool:
        """Whether the transition raises the speed (eq. 17-18) rather than lowering it (eq. 19-20)."""
        return self.v_target_mps > self.v_trig_mps

    def speed_at(self, t_s: float) -> float:
        """Recommended transition speed v_trans at absolute time ``t_s`` [m/s]."""
        return transition_speed_mps(self.v_trig_mps, self.v_target_mps, t_s - self.t_trig_s)

    def accel_at(self, t_s: float) -> float:
        """Acceleration of the transition speed at absolute time ``t_s`` [m/s^2]."""
        return transition_accel_mps2(self.v_trig_mps, self.v_target_mps, t_s - self.t_trig_s)

    def done(self, t_s: float) -> bool:
        """Whether the transition has reached its target speed at ``t_s``."""
        return t_s - self.t_trig_s >= self.duration_s


@dataclass(frozen=True)
class TransitionParams:
    """When the Transition State is used after a V2I manoeuvre, and how it is tracked."""

    trigger_mps: float = 1.0
    """A return to Eco-Cruise with a speed difference above this uses the Transition State; below, the Eco-Cruise
    tracking closes the difference without a noticeable jump [m/s]."""
    done_mps: float = 0.3
    """The Transition State ends early when the speed is this close to the Eco-Cruise speed [m/s]."""
    gain_per_s: float = 1.0
    """Feedback gain tracking the Transition State's speed (a 1 s time constant) [1/s]."""

    def __post_init__(self) -> None:
        for name in ("trigger_mps", "done_mps", "gain_per_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


class TransitionMode:
    """The Transition State (Speed-Up / Speed-Down, eq. 17-20) as a mode.

    :meth:`reset` arms it: the next :meth:`decide` starts a transition from the ego's speed to
    ``ctx.reference_speed_mps`` (the Eco-Cruise speed at the ego) if they differ by more than ``trigger_mps``.
    Further decisions follow it; it applies until its duration is over or the speed is within ``done_mps`` of the
    Eco-Cruise speed, then it is finished until the next reset. The decision's ``label`` is ``speed-up`` or
    ``speed-down``.
    """

    name = "transition"

    def __init__(self, params: TransitionParams | None = None) -> None:
        self.params = params if params is not None else TransitionParams()
        self.reset()

    def reset(self) -> None:
        """Arm: the next decision starts a transition (or finishes at once if none is needed)."""
        self._armed = True
        self._state: TransitionState | None = None

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Follow the transition towards ``ctx.reference_speed_mps``."""
        v_ec = ctx.reference_speed_mps if ctx.reference_speed_mps is not None else obs.speed_limit_mps
        p = self.params
        if self._armed:
            self._armed = False
            if abs(obs.speed_mps - v_ec) > p.trigger_mps:
                self._state = TransitionState(obs.speed_mps, v_ec, obs.t_s)
        tr = self._state
        if tr is not None and (tr.done(obs.t_s) or abs(obs.speed_mps - v_ec) < p.done_mps):
            self._state = tr = None
        if tr is None:
            return Decision(
                accel_mps2=0.0, speed_mps=v_ec, applies=False, finished=True, reason="no transition"
            )
        v_tr = tr.speed_at(obs.t_s)
        a = tr.accel_at(obs.t_s) + p.gain_per_s * (v_tr - obs.speed_mps)
        return Decision(
            accel_mps2=a,
            speed_mps=v_tr,
            label="speed-up" if tr.is_speed_up else "speed-down",
            reason=f"Transition State from {tr.v_trig_mps:.1f} to {tr.v_target_mps:.1f} m/s",
        )
