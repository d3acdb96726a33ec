"""The mandatory-stops room: full stops the controller makes itself (the paper's case 1 at every signal and STOP
sign, and the route's end), and the crossing of a STOP sign's junction after the wait."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ecodrive.control.cruise import CruiseRoom
from ecodrive.control.proposal import Proposal
from ecodrive.control.stopping import stop_accel_mps2
from ecodrive.control.types import ControllerParams, Observation, SpeedReference

STOPPING_ZONE_EXTRA_M = 3.0
"""Case 1: the terminal stop law takes over this far before the comfort braking distance of a stop [m]."""
STOP_PASSED_M = 1.0
"""A mandatory stop this far behind the front is over [m]."""
STOP_REACHED_M = 0.6
"""The stop counts as made with the front this close to the line (within the 0.5 m tolerance and the 0.25 m
aim before the line) [m]."""
PROFILE_PREVIEW_M = 5.0
"""A stop begins only where the Eco-Cruise profile this far ahead is not faster than the ego (the profile
itself slows for the stop) [m]."""
PROFILE_SLACK_MPS = 0.5
"""Speed margin of that check [m/s]."""
TERMINAL_LAW_M = 1.0
"""Closer than this to the line only the terminal stop law acts (no Eco-Cruise tracking) [m]."""
MIN_HORIZON_M = 0.01
"""Shortest preview horizon handed to Eco-Cruise [m]."""
CROSSING_CLEARED_M = 5.0
"""A STOP sign's junction counts as crossed once the front is this far past its line [m]. The runner's map
(``sim.observe``) reports a STOP sign until the front is 0.5 m past it, so in closed loop the crossing ends there,
when the sign leaves the observation."""


@dataclass(frozen=True)
class MandatoryStop:
    """A place where the ego must come to a full stop: a signal (case 1), a STOP sign (case 1), the route's end."""

    id: str
    position_m: float
    kind: Literal["signal", "stop_sign", "end"]


@dataclass
class _StopState:
    stop: MandatoryStop
    stopped_since_s: float | None = None


class JunctionCrossing:
    """The STOP sign whose junction the ego is crossing after its wait (the simulator's right-of-way logic
    takes the crossing over until the front is ``CROSSING_CLEARED_M`` past the line)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Not crossing."""
        self.sign_id: str | None = None

    def start(self, sign_id: str) -> None:
        """The ego starts crossing the junction of ``sign_id``."""
        self.sign_id = sign_id

    def crossing(self, obs: Observation) -> bool:
        """Whether the ego is still crossing (and forget the sign once it is not)."""
        if self.sign_id is None:
            return False
        sign = obs.next_stop_sign
        if sign is None or sign.id != self.sign_id or sign.distance_m < -CROSSING_CLEARED_M:
            self.sign_id = None
            return False
        return True


class MandatoryStops:
    """Stops at a fixed list of places, in order: brake on the terminal law, wait, release (a STOP sign after
    its wait and when the junction is clear, a signal at green, the route's end never)."""

    def __init__(
        self,
        stops: tuple[MandatoryStop, ...],
        params: ControllerParams,
        reference: SpeedReference,
        crossing: JunctionCrossing,
    ) -> None:
        self.stops = tuple(sorted(stops, key=lambda x: x.position_m))
        self.params = params
        self.reference = reference
        self.crossing = crossing
        self.reset()

    def reset(self) -> None:
        """Back to the first stop."""
        self._idx = 0
        self._state: _StopState | None = None

    def next_stop(self, s_m: float) -> MandatoryStop | None:
        """The stop being made, else the next one ahead."""
        if self._state is not None:
            return self._state.stop
        while self._idx < len(self.stops):
            st = self.stops[self._idx]
            if st.position_m > s_m - STOP_PASSED_M:
                return st
            self._idx += 1
        return None

    def horizon_m(self, obs: Observation) -> float | None:
        """Distance to the next stop (Eco-Cruise's preview ends there), ``None`` without one [m]."""
        nxt = self.next_stop(obs.s_m + MIN_HORIZON_M)
        return None if nxt is None else max(nxt.position_m - obs.s_m, MIN_HORIZON_M)

    def _release_ok(self, obs: Observation, st: _StopState) -> bool:
        if st.stop.kind == "end":
            return False
        if st.stop.kind == "stop_sign":
            waited = obs.t_s - (st.stopped_since_s or obs.t_s)
            return waited + 1e-9 >= self.params.stop_sign_wait_s and obs.junction_clear
        seen = obs.perceived_signal
        if seen is not None and seen.signal_id == st.stop.id:
            return seen.state == "G"  # the camera sees the light the ego waits at
        for msg in obs.spat:
            if msg.signal_id == st.stop.id:
                return msg.state == "G"
        return False  # neither the camera nor SPaT tells the state of the signal the ego waits at: stay

    def propose(self, obs: Observation, cruise: CruiseRoom) -> Proposal | None:
        """The command while a stop is being made (``emergency``: the terminal law may brake beyond the jerk
        limiter), else ``None``."""
        stop = self.next_stop(obs.s_m)
        if stop is None:
            return None
        d = stop.position_m - obs.s_m
        st = self._state
        zone = obs.speed_mps**2 / (2 * self.params.comfort_decel_mps2) + STOPPING_ZONE_EXTRA_M
        if (
            st is None
            and d <= zone
            and self.reference.speed_at(obs.s_m + min(d, PROFILE_PREVIEW_M))
            < obs.speed_mps + PROFILE_SLACK_MPS
        ):
            st = self._state = _StopState(stop)
        if st is None:
            return None
        if st.stopped_since_s is None and obs.speed_mps < self.params.stop_speed_mps and d < STOP_REACHED_M:
            st.stopped_since_s = obs.t_s
        if st.stopped_since_s is None:
            a = stop_accel_mps2(obs.speed_mps, d, self.params.control_period_s)
            rec = cruise.track(obs, max(d, MIN_HORIZON_M))
            a = min(a, rec.accel_mps2) if d > TERMINAL_LAW_M else a
            return Proposal(
                a, "eco-cruise", f"stopping at {stop.kind} {stop.id}", rec.speed_mps, emergency=True
            )
        if not self._release_ok(obs, st):
            return Proposal(
                -self.params.comfort_decel_mps2,
                "stop-wait",
                f"waiting at {stop.kind} {stop.id}",
                0.0,
                emergency=True,
            )
        self._state = None
        self._idx += 1
        if stop.kind == "stop_sign":
            self.crossing.start(stop.id)
        return None
