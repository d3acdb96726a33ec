"""The approach to a signal whose SPaT is not trusted: only plans that can stop.

``obs.spat[0]`` is then :class:`~ecodrive.control.signal_trust.SignalTrust`'s message built from the camera.
Stopped at the line: wait until the camera sees green, then Eco-Departure. Green (or a yellow too late to stop
for): pass. Red or a yellow to stop for: an Eco-Approach stop. Light out of view: Eco-Cruise, braking as needed to
stay able to stop at the line.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ecodrive.control.modes.eco_approach import standstill_accel_mps2
from ecodrive.control.proposal import Proposal
from ecodrive.control.signal_trust import SignalStatus, SignalTrustParams, stoppable_accel_mps2
from ecodrive.control.stopping import MIN_STOP_ROOM_M, STOP_TARGET_BEFORE_LINE_M, stopped_at_line
from ecodrive.control.types import ControllerParams, Observation

if TYPE_CHECKING:
    from ecodrive.control.v2i import V2iRoom

YELLOW_GO_MIN_SPEED_MPS = 0.1
"""A yellow is run on time only from at least this speed (slower, the time to the line is unbounded) [m/s]."""
YELLOW_BRAKE_SHARE = 0.9
"""Undecided by time, a yellow is stopped for when that needs at most this share of the braking limit [-]."""


class FallbackApproach:
    """The approach to a signal without trusted SPaT (module docstring)."""

    def __init__(self, params: ControllerParams, trust: SignalTrustParams, stopped_zone_m: float) -> None:
        self.params = params
        self.trust = trust
        self.stopped_zone_m = stopped_zone_m
        """The ego stands at the line when stopped this close to it [m]."""
        self.reset()

    def reset(self) -> None:
        """No signal approached without SPaT."""
        self._signal: str | None = None
        self._yellow_run: dict[str, bool] = {}

    def trusted_again(self, room: V2iRoom, signal_id: str) -> None:
        """SPaT is back for a signal approached without it: plan afresh."""
        if self._signal == signal_id:
            self._signal = None
            room.reset_signal_modes()

    def _yellow_run_ok(self, obs: Observation, status: SignalStatus) -> bool:
        """Whether to run a yellow the camera sees; decided once per yellow: stop when that needs at most
        ``yellow_stop_decel_mps2``; else go when the front reaches the line well before the assumed yellow ends;
        else stop if the brakes can, go if not."""
        sid = status.signal_id
        if sid in self._yellow_run:
            return self._yellow_run[sid]
        tp = self.trust
        v = max(obs.speed_mps, 0.0)
        room = status.distance_m - STOP_TARGET_BEFORE_LINE_M
        need = v * v / (2.0 * room) if room > MIN_STOP_ROOM_M else math.inf
        since = status.yellow_seen_since_s
        left_s = since + tp.min_yellow_s - obs.t_s if since is not None else 0.0
        if need <= tp.yellow_stop_decel_mps2:
            go = False
        elif v > YELLOW_GO_MIN_SPEED_MPS and status.distance_m / v <= left_s - tp.yellow_go_margin_s:
            go = True
        else:
            go = need > YELLOW_BRAKE_SHARE * self.params.max_brake_decel_mps2
        self._yellow_run[sid] = go
        return go

    def propose(self, room: V2iRoom, obs: Observation, status: SignalStatus) -> Proposal:
        """The command at a signal whose SPaT is not trusted."""
        from ecodrive.control.v2i import RoadPhase

        sid, d, seen = status.signal_id, status.distance_m, status.perceived_state
        if self._signal != sid:
            self._signal = sid
            room.reset_signal_modes()
        if seen != "Y":
            self._yellow_run.pop(sid, None)
        why = f"SPaT of {sid} not trusted ({status.reason})"
        dt = self.params.control_period_s
        room.go(RoadPhase.APPROACH)
        if stopped_at_line(obs.speed_mps, d, self.params.stop_speed_mps, self.stopped_zone_m):
            if seen == "G":
                return room.depart(obs, f"{why}: the camera sees green")
            a = standstill_accel_mps2(obs.speed_mps, dt, self.params.comfort_decel_mps2)
            return Proposal(a, "eco-approach", f"{why}: waiting for the camera to see green", 0.0)
        if seen == "G" or (seen == "Y" and self._yellow_run_ok(obs, status)):
            cruise = room.cruise.propose(obs, "")
            light = "green" if seen == "G" else "a yellow too late to stop for"
            return Proposal(
                cruise.accel_mps2,
                "cautious-approach",
                f"{why}: the camera sees {light}: passing",
                cruise.v_ref_mps,
            )
        if seen is not None:
            rec = room.approach.decide(obs)
            light = "red" if seen == "R" else "yellow"
            # beyond the comfort limit (caught late by a wrong SPaT): the constant deceleration that stops on
            # the line, up to the braking limit, rather than the approach's jerk-limited emergency profile
            a_stop = stoppable_accel_mps2(obs.speed_mps, d, dt, self.params.comfort_decel_mps2)
            if math.isfinite(a_stop):
                return Proposal(a_stop, "eco-approach", f"{why}: the camera sees {light}: braking hard", 0.0)
            return Proposal(
                rec.accel_mps2, "eco-approach", f"{why}: the camera sees {light}: {rec.reason}", rec.speed_mps
            )
        cruise = room.cruise.propose(obs, "")
        a_stop = stoppable_accel_mps2(obs.speed_mps, d, dt, self.trust.fallback_brake_onset_mps2)
        return Proposal(
            min(cruise.accel_mps2, a_stop),
            "cautious-approach",
            f"{why}: light out of view: staying able to stop",
            cruise.v_ref_mps,
        )
