"""The V2I room: the sequencing of Pass-at-Green, Eco-Approach, Eco-Departure and Eco-Stop (the paper's Figure 6)
as an explicit state machine.

The road phase (:class:`RoadPhase`) says which V2I manoeuvre is under way; :data:`TRANSITIONS` lists the changes
of phase that may happen (anything else is a bug and raises). Each step :meth:`V2iRoom.propose` looks at the next
STOP sign and the next signal in SPaT range (through :class:`~ecodrive.control.signal_trust.SignalTrust`'s
verdict) and proposes a command:

- an Eco-Departure under way goes on until finished (or until a new signal's Pass-at-Green takes over);
- a STOP sign nearer than the next signal: Eco-Stop (stop, wait, creep up after a queue), then the DP profile's
  departure from rest once the junction gives the ego its turn;
- a signal: its fallback approach when SPaT is not trusted (:mod:`ecodrive.control.v2i_fallback`); stopped at
  its line, Eco-Departure at green; else Pass-at-Green when a pass in green is feasible, otherwise Eco-Approach;
- nothing ahead: Eco-Cruise, through the Transition State after a manoeuvre.
"""

from __future__ import annotations

import enum
from collections import deque
from collections.abc import Mapping
from types import MappingProxyType

from ecodrive.control.cruise import CruiseRoom
from ecodrive.control.mandatory import JunctionCrossing
from ecodrive.control.modes.eco_stop import CREEP_MAX_SPEED_MPS, creep_accel_mps2
from ecodrive.control.proposal import Proposal
from ecodrive.control.signal_trust import SignalStatus
from ecodrive.control.stopping import stopped_at_line
from ecodrive.control.types import ControllerParams, Mode, Observation, SpeedReference
from ecodrive.control.v2i_fallback import FallbackApproach

DP_DEPARTURE_RAMP_DONE_MPS2 = 0.05
"""The DP profile's departure from a STOP sign is over where the profile's acceleration falls below this [m/s^2]."""
DP_DEPARTURE_SPEED_SLACK_MPS = 0.3
"""... and the ego is within this of the profile's speed [m/s]."""
DP_DEPARTURE_SIGNAL_M = 150.0
"""... or a signal is this close: the V2I modes take over [m]."""


HISTORY_LENGTH = 1000
"""Changes of phase kept in :attr:`V2iRoom.history` (a run makes a few dozen) [-]."""


class RoadPhase(enum.Enum):
    """The V2I manoeuvre under way."""

    CRUISE = "cruise"
    PAG = "pag"
    APPROACH = "approach"
    DEPARTURE = "departure"
    """Eco-Departure after a red light (or on the fallback approach)."""
    DEPARTURE_DP = "departure-dp"
    """The DP profile's departure from rest at a STOP sign."""
    ECO_STOP = "eco-stop"


_MANOEUVRES = frozenset({RoadPhase.CRUISE, RoadPhase.PAG, RoadPhase.APPROACH, RoadPhase.ECO_STOP})
TRANSITIONS: Mapping[RoadPhase, frozenset[RoadPhase]] = MappingProxyType(
    {
        **{
            p: (_MANOEUVRES | {RoadPhase.DEPARTURE, RoadPhase.DEPARTURE_DP}) - {p}
            for p in (RoadPhase.CRUISE, RoadPhase.PAG, RoadPhase.APPROACH, RoadPhase.ECO_STOP)
        },
        RoadPhase.DEPARTURE: frozenset({RoadPhase.CRUISE}),
        RoadPhase.DEPARTURE_DP: frozenset({RoadPhase.CRUISE}),
    }
)
"""The changes of phase that may happen: between cruising and the manoeuvres at a signal or STOP sign freely (the
next object ahead decides); a departure ends only in cruise."""

LEAVES_WITH_TRANSITION = frozenset({RoadPhase.PAG, RoadPhase.APPROACH, RoadPhase.ECO_STOP})
"""Phases left for cruise through the Transition State when nothing is ahead any more."""


class V2iRoom:
    """The V2I sequencing (module docstring)."""

    def __init__(
        self,
        params: ControllerParams,
        reference: SpeedReference,
        modes: dict[str, Mode],
        cruise: CruiseRoom,
        crossing: JunctionCrossing,
        fallback: FallbackApproach,
        stopped_zone_m: float,
        stop_sign_zone_m: float,
    ) -> None:
        self.params = params
        self.reference = reference
        self.pag = modes["pass-at-green"]
        self.approach = modes["eco-approach"]
        self.departure = modes["eco-departure"]
        self.eco_stop = modes["eco-stop"]
        self.cruise = cruise
        self.crossing = crossing
        self.fallback = fallback
        self.stopped_zone_m = stopped_zone_m
        """The ego stands at a signal's line when stopped this close to it (Eco-Approach's zone) [m]."""
        self.stop_sign_zone_m = stop_sign_zone_m
        """... and at a STOP line (Eco-Stop's zone); slow short of it, the ego creeps up [m]."""
        self.history: deque[tuple[RoadPhase, RoadPhase]] = deque(maxlen=HISTORY_LENGTH)
        """The latest changes of phase since the reset, in order."""
        self.reset()

    def reset(self) -> None:
        """Cruising, no signal or sign met yet."""
        for mode in (self.pag, self.approach, self.departure, self.eco_stop):
            mode.reset()
        self.fallback.reset()
        self.phase = RoadPhase.CRUISE
        self._signal_id: str | None = None
        self._stop_sign_done: str | None = None
        self.history.clear()

    def go(self, phase: RoadPhase) -> None:
        """Change the phase (a change not in :data:`TRANSITIONS` raises)."""
        if phase is self.phase:
            return
        if phase not in TRANSITIONS[self.phase]:
            raise RuntimeError(
                f"V2I phase {self.phase.value} -> {phase.value} is not a transition of the room"
            )
        self.history.append((self.phase, phase))
        self.phase = phase

    def reset_signal_modes(self) -> None:
        """Plan afresh at the next signal (Pass-at-Green and Eco-Approach forget their plans)."""
        self.pag.reset()
        self.approach.reset()

    def depart(self, obs: Observation, why: str | None = None) -> Proposal:
        """Start an Eco-Departure from the line."""
        self.go(RoadPhase.DEPARTURE)
        self.departure.reset()
        rec = self.departure.decide(obs)
        return Proposal(rec.accel_mps2, "eco-departure", why or rec.reason, rec.speed_mps)

    def propose(self, obs: Observation, status: SignalStatus | None) -> Proposal:
        """This step's V2I command."""
        msg = obs.spat[0] if obs.spat else None
        sign = obs.next_stop_sign
        cross = self.crossing.crossing(obs)
        # -- Eco-Departure in progress (after a red light or a STOP sign)
        if self.phase is RoadPhase.DEPARTURE:
            if msg is None or msg.signal_id == self._signal_id:
                rec = self.departure.decide(obs)
                if not rec.finished:
                    return Proposal(rec.accel_mps2, "eco-departure", rec.reason, rec.speed_mps, cross)
                self.go(RoadPhase.CRUISE)
                self.cruise.begin_transition(obs)
            else:
                self.go(RoadPhase.CRUISE)
        if self.phase is RoadPhase.DEPARTURE_DP:
            v_ec = float(self.reference.speed_at(obs.s_m))
            ramp_done = (
                float(self.reference.accel_at(obs.s_m)) <= DP_DEPARTURE_RAMP_DONE_MPS2
                and obs.speed_mps >= v_ec - DP_DEPARTURE_SPEED_SLACK_MPS
            )
            if ramp_done or (msg is not None and msg.distance_m < DP_DEPARTURE_SIGNAL_M):
                self.go(RoadPhase.CRUISE)
            else:
                rec = self.cruise.track_to_next_stop(obs)
                why = "DP departure from the STOP sign"
                return Proposal(rec.accel_mps2, "eco-departure", why, rec.speed_mps, cross)
        # -- STOP sign from the map, nearer than the next signal
        sign_first = sign is not None and (msg is None or sign.distance_m < msg.distance_m)
        if sign is not None and sign.id == self._stop_sign_done:
            sign_first = False
        if sign_first and sign is not None:
            rec = self.eco_stop.decide(obs)
            if rec.finished:
                if obs.junction_clear:
                    self._stop_sign_done = sign.id
                    self.crossing.start(sign.id)
                    # Eco-Departure along the DP profile, which starts from rest at the sign (the paper's DP
                    # Eco-Departure)
                    self.go(RoadPhase.DEPARTURE_DP)
                    dp = self.cruise.track_to_next_stop(obs)
                    why = "STOP sign: the junction is clear"
                    return Proposal(dp.accel_mps2, "eco-departure", why, dp.speed_mps, True)
                hold = -self.params.comfort_decel_mps2
                return Proposal(hold, "eco-stop", "STOP sign: waiting for the junction", 0.0, False)
            if rec.applies:
                self.go(RoadPhase.ECO_STOP)
                if obs.speed_mps < CREEP_MAX_SPEED_MPS and sign.distance_m > self.stop_sign_zone_m:
                    # slow short of the line (behind a queue that has since moved on): creep up to it
                    a = creep_accel_mps2(obs.speed_mps, sign.distance_m, self.params)
                    why = f"creeping up to STOP sign {sign.id}"
                    return Proposal(a, "eco-stop", why, obs.speed_mps, cross)
                return Proposal(rec.accel_mps2, "eco-stop", rec.reason, rec.speed_mps, cross)
        # -- a signal in SPaT range
        if msg is not None and msg.distance_m > 0.0:
            if msg.signal_id != self._signal_id:
                self._signal_id = msg.signal_id
                self.reset_signal_modes()
            if status is not None and not status.trusted and status.signal_id == msg.signal_id:
                prop = self.fallback.propose(self, obs, status)
                prop.cross_junction = cross
                return prop
            self.fallback.trusted_again(self, msg.signal_id)
            if self.phase is RoadPhase.APPROACH and stopped_at_line(
                obs.speed_mps, msg.distance_m, self.params.stop_speed_mps, self.stopped_zone_m
            ):
                if msg.state == "G":
                    prop = self.depart(obs, "green: Eco-Departure")
                    prop.cross_junction = cross
                    return prop
                rec = self.approach.decide(obs)
                return Proposal(rec.accel_mps2, "eco-approach", rec.reason, 0.0, cross)
            pag = self.pag.decide(obs)
            if pag.applies:
                self.go(RoadPhase.PAG)
                return Proposal(pag.accel_mps2, "pass-at-green", pag.reason, pag.speed_mps, cross)
            rec = self.approach.decide(obs)
            self.go(RoadPhase.APPROACH)
            return Proposal(rec.accel_mps2, "eco-approach", rec.reason, rec.speed_mps, cross)
        # -- nothing ahead: back to Eco-Cruise (through the Transition State after a manoeuvre)
        if self.phase in LEAVES_WITH_TRANSITION:
            self.cruise.begin_transition(obs)
            self.go(RoadPhase.CRUISE)
        prop = self.cruise.propose(obs, "no signal or STOP sign ahead")
        prop.cross_junction = cross
        return prop
