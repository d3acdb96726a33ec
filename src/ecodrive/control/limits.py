"""The limit chain: the filters every command passes through after the rooms, in this order.

1. :class:`JerkLimiter`: comfort; the acceleration rises at most at the jerk limit and falls at most 2.5 times as
   fast while a mode brakes within comfort (a mandatory stop's terminal law and braking beyond comfort pass).
2. :class:`GreenConfirmCap`: approaching a red on trusted SPaT, stay able to stop if the announced green does
   not come.
3. :class:`MapSpeedLimit`: never above the speed limit, here or where it drops ahead.
4. :class:`RedLightGuard`: whatever a mode or SPaT says, stop before a line the camera sees red.
5. :class:`SafetyFilter`: the safety layer (Gipps/RSS gap to the lead) beneath everything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from ecodrive.control.modes.eco_approach import line_guard_accel_mps2
from ecodrive.control.safety import SafetyLayer
from ecodrive.control.signal_trust import SignalStatus, SignalTrustParams, can_stop_after_s
from ecodrive.control.types import ControllerParams, Observation, SpeedReference

BRAKE_JERK_FACTOR = 2.5
"""While a mode brakes within comfort, the acceleration may fall this many times faster than the jerk limit lets
it rise: a braking mode is answered within about 0.4 s of its request [-]."""
SPEED_LIMIT_BRAKE_ONSET_MPS2 = 0.3
"""When the ego is faster than the Eco-Cruise profile (after PaG, say), a lower speed limit ahead starts to bind
once reaching it needs this deceleration; the ego then slows at that nearly constant rate and meets the limit at
its sign without a jerk [m/s^2]."""
PROFILE_LIMIT_ONSET_SHARE = 0.6
"""On the profile the limit ahead binds only from this share of the comfort deceleration: the profile obeys it,
but its last stages before a lower limit can brake at the full comfort deceleration, which the jerk-limited
tracking reaches a little late [-]."""
ABOVE_PROFILE_MPS = 0.5
"""The ego counts as faster than the profile beyond this margin [m/s]."""
MIN_LIMIT_ROOM_M = 0.05
"""Smallest distance to a lower limit the braking for it divides by [m]."""


def _no_commit(self: object, accel_mps2: float) -> None:
    """A filter that keeps no state across steps."""


@dataclass(slots=True)
class LimitedCommand:
    """The command as it passes through the chain."""

    accel_mps2: float
    reason: str
    emergency: bool
    """Skip the jerk limiter (a mandatory stop's terminal law)."""
    signal_status: SignalStatus | None
    """The next signal's trust, for :class:`GreenConfirmCap`."""
    safety_override: bool = False


class LimitFilter(Protocol):
    """One filter of the chain."""

    name: str

    def reset(self) -> None:
        """Forget the previous run."""
        ...

    def apply(self, obs: Observation, cmd: LimitedCommand) -> None:
        """Limit ``cmd`` in place."""
        ...

    def committed(self, accel_mps2: float) -> None:
        """The acceleration finally commanded this step."""
        ...


class JerkLimiter:
    name = "jerk"

    def __init__(self, params: ControllerParams) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        self._a_prev = 0.0

    def apply(self, obs: Observation, cmd: LimitedCommand) -> None:
        if cmd.emergency:
            return
        a = cmd.accel_mps2
        j = self.params.jerk_limit_mps3 * self.params.control_period_s
        if a > self._a_prev + j:
            cmd.accel_mps2 = self._a_prev + j
        elif a < self._a_prev - BRAKE_JERK_FACTOR * j and a > -self.params.comfort_decel_mps2:
            cmd.accel_mps2 = self._a_prev - BRAKE_JERK_FACTOR * j

    def committed(self, accel_mps2: float) -> None:
        self._a_prev = accel_mps2


class GreenConfirmCap:
    """``a``, or the comfort deceleration when ``a`` would leave the ego unable to stop for a red whose announced
    end does not come.

    Approaching a red on trusted SPaT, the camera tells only at the announced green's start (plus the tolerance)
    whether the green came; if not, the ego must still be able to stop, with ``confirm_brake_decel_mps2``. The
    filter lets a command through while braking at the comfort limit from the next period on would keep that
    possible, and brakes at the comfort limit when not: the least intervention that keeps a way out."""

    name = "green-confirm"

    def __init__(self, params: ControllerParams, trust: SignalTrustParams) -> None:
        self.params = params
        self.trust = trust

    def reset(self) -> None:
        pass

    def _cap(self, obs: Observation, status: SignalStatus | None, a_mps2: float) -> float:
        if status is None or not status.trusted or status.perceived_state == "G" or not obs.spat:
            return a_mps2
        msg = obs.spat[0]
        if msg.signal_id != status.signal_id:
            return a_mps2
        t, v, d = obs.t_s, max(obs.speed_mps, 0.0), status.distance_m
        if msg.state == "R":
            t_green = max(msg.min_end_time_s, msg.likely_end_time_s)
        elif msg.state == "Y" and msg.program is not None:
            if v > self.params.stop_speed_mps and t + d / v <= msg.min_end_time_s:
                return a_mps2  # crossing within the yellow: Pass-at-Green's yellow rule
            t_green = msg.program.state_at(msg.min_end_time_s + 1e-6)[1]
        else:
            return a_mps2
        dt = self.params.control_period_s
        wait_s = t_green + self.trust.switch_tolerance_s + dt - t
        if not math.isfinite(wait_s) or wait_s <= 0.0:
            return a_mps2
        b_c = self.params.comfort_decel_mps2
        if can_stop_after_s(d, v, a_mps2, wait_s, dt, b_c, self.trust.confirm_brake_decel_mps2):
            return a_mps2
        return min(a_mps2, -b_c)

    def apply(self, obs: Observation, cmd: LimitedCommand) -> None:
        a = self._cap(obs, cmd.signal_status, cmd.accel_mps2)
        if a < cmd.accel_mps2:
            cmd.accel_mps2 = a
            cmd.reason = f"{cmd.reason}; ready to stop if the announced green does not come"

    committed = _no_commit


class MapSpeedLimit:
    name = "speed-limit"

    def __init__(self, params: ControllerParams, reference: SpeedReference) -> None:
        self.params = params
        self.reference = reference

    def reset(self) -> None:
        pass

    def apply(self, obs: Observation, cmd: LimitedCommand) -> None:
        dt = self.params.control_period_s
        v = obs.speed_mps
        a = min(cmd.accel_mps2, (obs.speed_limit_mps - v) / dt)
        v_next = obs.next_speed_limit_mps
        if v_next is not None and v_next < v:
            d = obs.next_speed_limit_distance_m - v * dt
            a_req = (v_next**2 - v**2) / (2.0 * max(d, MIN_LIMIT_ROOM_M))
            above_profile = v > float(self.reference.speed_at(obs.s_m)) + ABOVE_PROFILE_MPS
            onset = (
                SPEED_LIMIT_BRAKE_ONSET_MPS2
                if above_profile
                else PROFILE_LIMIT_ONSET_SHARE * self.params.comfort_decel_mps2
            )
            if a_req < -onset:
                # never ask for more than reaching the new limit within one period
                a = min(a, max(a_req, (v_next - v) / dt))
        cmd.accel_mps2 = a

    committed = _no_commit


class RedLightGuard:
    name = "red-light"

    def __init__(self, params: ControllerParams, trust: SignalTrustParams) -> None:
        self.params = params
        self.trust = trust

    def reset(self) -> None:
        pass

    def apply(self, obs: Observation, cmd: LimitedCommand) -> None:
        seen = obs.perceived_signal
        if seen is None or seen.state != "R" or seen.distance_m < 0.0:
            return
        a_red = line_guard_accel_mps2(
            obs.speed_mps,
            cmd.accel_mps2,
            seen.distance_m,
            self.params.control_period_s,
            self.trust.red_guard_m,
            self.params.max_brake_decel_mps2,
        )
        if a_red < cmd.accel_mps2:
            cmd.accel_mps2 = a_red
            cmd.reason = f"the camera sees {seen.signal_id} red: stopping before the line"

    committed = _no_commit


class SafetyFilter:
    name = "safety"

    def __init__(self, layer: SafetyLayer) -> None:
        self.layer = layer
        self.log: list[dict[str, float | str]] = []
        """Every override: time, position, cause, commanded acceleration."""

    def reset(self) -> None:
        self.log.clear()

    def apply(self, obs: Observation, cmd: LimitedCommand) -> None:
        safe = self.layer.apply(obs, cmd.accel_mps2)
        if safe.overridden:
            self.log.append(
                {"t_s": obs.t_s, "s_m": obs.s_m, "cause": safe.cause, "accel_mps2": safe.accel_mps2}
            )
            cmd.reason = f"safety override: {safe.cause}"
            cmd.safety_override = True
        cmd.accel_mps2 = safe.accel_mps2

    committed = _no_commit


class LimitChain:
    """The filters in order (module docstring)."""

    def __init__(self, filters: list[LimitFilter]) -> None:
        self.filters = filters
        self._apply = [f.apply for f in filters]
        self._committed = [f.committed for f in filters if type(f).committed is not _no_commit]

    def reset(self) -> None:
        for f in self.filters:
            f.reset()

    def apply(self, obs: Observation, cmd: LimitedCommand) -> LimitedCommand:
        for apply in self._apply:
            apply(obs, cmd)
        a = cmd.accel_mps2
        for committed in self._committed:
            committed(a)
        return cmd
