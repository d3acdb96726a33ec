"""The cruise room: Eco-Cruise along the DP profile, through the Transition State after a V2I manoeuvre."""

from __future__ import annotations

from collections.abc import Callable

from ecodrive.control.proposal import Proposal
from ecodrive.control.types import Decision, Mode, ModeContext, Observation, SpeedReference


class CruiseRoom:
    """Eco-Cruise, or the Transition State (Speed-Up / Speed-Down, eq. 17-20) while one is under way.

    :meth:`begin_transition` is called when a V2I manoeuvre ends; the transition then runs until it is finished
    (its duration over, or the speed close to the Eco-Cruise speed).
    """

    def __init__(
        self,
        reference: SpeedReference,
        eco_cruise: Mode,
        transition: Mode,
        horizon_m: Callable[[Observation], float | None],
    ) -> None:
        self.reference = reference
        self.eco_cruise = eco_cruise
        self.transition = transition
        self.horizon_m = horizon_m
        """Where Eco-Cruise's preview ends: the distance to the next mandatory stop, ``None`` for none [m]."""
        self.reset()

    def reset(self) -> None:
        """No transition under way."""
        self.eco_cruise.reset()
        self.transition.reset()
        self._in_transition = False

    def _ctx(self, obs: Observation) -> ModeContext:
        return ModeContext(reference_speed_mps=float(self.reference.speed_at(obs.s_m)))

    def begin_transition(self, obs: Observation) -> None:
        """Start the Transition State from the ego's speed to the Eco-Cruise speed (none if they are close)."""
        self.transition.reset()
        self._in_transition = not self.transition.decide(obs, self._ctx(obs)).finished

    def track(self, obs: Observation, horizon_m: float | None) -> Decision:
        """Eco-Cruise's decision, its preview ending ``horizon_m`` ahead."""
        return self.eco_cruise.decide(obs, ModeContext(horizon_m=horizon_m))

    def track_to_next_stop(self, obs: Observation) -> Decision:
        """Eco-Cruise's decision, its preview ending at the next mandatory stop."""
        return self.track(obs, self.horizon_m(obs))

    def propose(self, obs: Observation, reason: str) -> Proposal:
        """The Transition State while one is under way, else Eco-Cruise."""
        if self._in_transition:
            d = self.transition.decide(obs, self._ctx(obs))
            if d.applies:
                return Proposal(d.accel_mps2, d.label, d.reason, d.speed_mps)
            self._in_transition = False
        rec = self.track_to_next_stop(obs)
        return Proposal(rec.accel_mps2, "eco-cruise", reason, rec.speed_mps)
