"""The High Level controller: a state machine over the driving modes (the paper's Figures 6, 7 and 9).

Every mode computes its recommendation each step (they run simultaneously); the controller picks one, smooths the
change through the Transition State where the recommended speed jumps, passes the result through the safety layer
and returns a :class:`~ecodrive.control.observation.Command`. Every mode change is logged with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ecodrive.control.observation import Command, Observation
from ecodrive.control.stopping import STOPPED_SPEED_MPS, stop_accel_mps2
from ecodrive.modes.base import ControllerParams, SpeedReference
from ecodrive.modes.eco_cruise import EcoCruise
from ecodrive.vehicle.params import VehicleParams

STOPPING_ZONE_EXTRA_M = 3.0
"""The terminal stop law takes over this far before the comfort braking distance of a mandatory stop [m]."""


@dataclass(frozen=True)
class MandatoryStop:
    """A place where the ego must come to a full stop: a signal (case 1), a STOP sign, or the route's end."""

    id: str
    position_m: float
    kind: str
    """``"signal"``, ``"stop_sign"`` or ``"end"``."""


@dataclass
class ModeLogEntry:
    """One logged mode change."""

    t_s: float
    s_m: float
    from_mode: str
    to_mode: str
    reason: str


@dataclass
class _StopState:
    stop: MandatoryStop
    stopped_since_s: float | None = None
    released: bool = False


@dataclass
class HighLevelController:
    """Eco-Cruise with mandatory stops (the paper's case 1). Later layers add V2I and V2V modes."""

    reference: SpeedReference
    params: ControllerParams
    vehicle: VehicleParams
    stops: tuple[MandatoryStop, ...] = ()
    log: list[ModeLogEntry] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.eco_cruise = EcoCruise(self.reference, self.params)
        self.reset()

    def reset(self) -> None:
        """Start a new run."""
        self._stop_idx = 0
        self._stop_state: _StopState | None = None
        self._mode = "start"
        self._a_prev = 0.0
        self.log.clear()

    @property
    def mode(self) -> str:
        """The active mode."""
        return self._mode

    def _set_mode(self, obs: Observation, mode: str, reason: str) -> None:
        if mode != self._mode:
            self.log.append(ModeLogEntry(obs.t_s, obs.s_m, self._mode, mode, reason))
            self._mode = mode

    def _next_stop(self, s_m: float) -> MandatoryStop | None:
        while self._stop_idx < len(self.stops) and self._stop_state is None:
            st = self.stops[self._stop_idx]
            if st.position_m > s_m - 1.0:
                return st
            self._stop_idx += 1
        if self._stop_state is not None:
            return self._stop_state.stop
        return None

    def _release_ok(self, obs: Observation, st: _StopState) -> bool:
        if st.stop.kind == "end":
            return False
        if st.stop.kind == "stop_sign":
            waited = obs.t_s - (st.stopped_since_s or obs.t_s)
            return waited + 1e-9 >= self.params.stop_sign_wait_s and obs.junction_clear
        for msg in obs.spat:
            if msg.signal_id == st.stop.id:
                return msg.state == "G"
        return False  # no SPaT for a signal we are stopped at: stay stopped

    def step(self, obs: Observation) -> Command:
        """The command for this control step."""
        stop = self._next_stop(obs.s_m)
        cross = False
        if stop is not None:
            d = stop.position_m - obs.s_m
            st = self._stop_state
            comfort = self.params.comfort_decel_mps2
            zone = obs.speed_mps**2 / (2 * comfort) + STOPPING_ZONE_EXTRA_M
            if st is None and d <= zone and self.reference.speed_at(obs.s_m + min(d, 5.0)) < obs.speed_mps + 0.5:
                st = self._stop_state = _StopState(stop)
            if st is not None:
                if st.stopped_since_s is None and obs.speed_mps < STOPPED_SPEED_MPS and d < 0.6:
                    st.stopped_since_s = obs.t_s
                if st.stopped_since_s is None:
                    a = stop_accel_mps2(obs.speed_mps, d)
                    rec = self.eco_cruise.update(obs, horizon_m=max(d, 0.01))
                    a = min(a, rec.accel_mps2) if d > 1.0 else a
                    self._set_mode(obs, "eco-cruise", f"stopping at {stop.kind} {stop.id}")
                    return self._finish(obs, a, rec.speed_mps, emergency=True)
                if not self._release_ok(obs, st):
                    self._set_mode(obs, "stop-wait", f"waiting at {stop.kind} {stop.id}")
                    return self._finish(obs, -self.params.comfort_decel_mps2, 0.0, emergency=True)
                # released: Eco-Departure along the DP profile
                self._stop_state = None
                self._stop_idx += 1
                cross = stop.kind == "stop_sign"
                self._set_mode(obs, "eco-cruise", f"departing {stop.kind} {stop.id}")
        horizon = None
        nxt = self._next_stop(obs.s_m + 0.01) if stop is None or self._stop_state is None else None
        if nxt is not None:
            horizon = max(nxt.position_m - obs.s_m, 0.01)
        rec = self.eco_cruise.update(obs, horizon_m=horizon)
        self._set_mode(obs, "eco-cruise", "following the DP profile")
        return self._finish(obs, rec.accel_mps2, rec.speed_mps, cross_junction=cross)

    def _finish(
        self, obs: Observation, a: float, v_ref: float, *, emergency: bool = False, cross_junction: bool = False
    ) -> Command:
        dt = self.params.control_period_s
        j = self.params.jerk_limit_mps3 * dt
        if not emergency:
            a = min(max(a, self._a_prev - j), self._a_prev + j)
        # the speed limit is a hard constraint: never exceed it at the end of the period
        a = min(a, (obs.speed_limit_mps - obs.speed_mps) / dt)
        if obs.next_speed_limit_mps is not None and obs.next_speed_limit_mps < obs.speed_mps:
            d = obs.next_speed_limit_distance_m - obs.speed_mps * dt
            if d < 50.0:
                a = min(a, (obs.next_speed_limit_mps**2 - obs.speed_mps**2) / (2.0 * max(d, 0.05)))
        self._a_prev = a
        return Command(
            accel_mps2=a,
            mode=self._mode,
            cross_junction=cross_junction,
            info={"v_ref_mps": v_ref},
        )
