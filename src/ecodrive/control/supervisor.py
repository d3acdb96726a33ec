"""The High Level controller: a state machine over the driving modes (the paper's Figures 6, 7 and 9).

Every mode that applies computes its recommendation each step (they run simultaneously); the controller picks:

- **road modes** (no traffic, Figure 6): Eco-Cruise by default; Pass-at-Green when a signal is in SPaT range and a
  pass in green is feasible, otherwise Eco-Approach (glide to the next green or stop at the line), then
  Eco-Departure at green; Eco-Stop at a STOP sign (stop, wait, Eco-Departure when the junction gives the ego its
  turn); after a V2I manoeuvre the Transition State (Speed-Up / Speed-Down, eq. 17-20) brings the speed back to
  Eco-Cruise without a jump. For the paper's case 1 the Eco-Cruise profile itself stops at every signal and the
  controller only waits for green.
- **car following** (Figure 7): when the lead is closer than ``follow_enter_gap_m`` (50 m, section 4; left again
  beyond ``follow_exit_gap_m``): ACC (lead without V2V), CACC (V2V lead) or Eco-CACC (erratic V2V lead), or the
  one mode a case fixes. The command is the lower of the road mode's and car following's accelerations, so the ego
  follows a lead and stops behind it at a red light, and no V2I plan pushes it closer than car following allows.
- **Lane Change** when the lead is erratic or too slow and a change is safe (gap acceptance).
- the **safety layer** beneath everything: emergency braking up to the vehicle's limit overrides any mode.

**SPaT it cannot trust.** :class:`SignalTrust` decides each step whether the next signal's SPaT may be used:
not when it is missing or older than ``max_spat_age_s``, nor (for the rest of the approach) once it contradicts
its own program or what the camera sees (``Observation.perceived_signal``). Then the controller uses only plans
that can stop (:meth:`HighLevelController._signal_fallback`): before the camera sees the light it stays able to
stop at the line; a red, or a yellow it can stop for, is an Eco-Approach stop; a green is passed; it departs when
the camera sees green. Whatever SPaT says, the ego never crosses a line the camera sees red.

Every mode change is logged with its reason; the active mode is the trace's ``mode`` column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

from ecodrive.control.modes.acc import AccMode
from ecodrive.control.modes.base import ControllerParams, SpeedReference
from ecodrive.control.modes.cacc import CaccMode, v2v_accel_mps2
from ecodrive.control.modes.eco_approach import EcoApproach, line_guard_accel_mps2, standstill_accel_mps2
from ecodrive.control.modes.eco_cacc import EcoCaccMode
from ecodrive.control.modes.eco_cruise import EcoCruise
from ecodrive.control.modes.eco_departure import EcoDeparture, EcoDepartureParams
from ecodrive.control.modes.eco_stop import EcoStop, EcoStopParams
from ecodrive.control.modes.lane_change import GapAcceptanceParams, LaneChangeMode, decide_lane_change
from ecodrive.control.modes.leader_monitor import LeaderMonitor
from ecodrive.control.modes.pass_at_green import PassAtGreen, PassAtGreenParams
from ecodrive.control.modes.transition import TransitionState
from ecodrive.control.safety import SafetyLayer
from ecodrive.control.stopping import STOP_TARGET_BEFORE_LINE_M, STOPPED_SPEED_MPS, stop_accel_mps2
from ecodrive.control.types import Command, Observation, SignalState, SpatMessage
from ecodrive.vehicle.params import VehicleParams

STOPPING_ZONE_EXTRA_M = 3.0
"""Case 1: the terminal stop law takes over this far before the comfort braking distance of a stop [m]."""
SPEED_LIMIT_BRAKE_ONSET_MPS2 = 0.3
"""When the ego is faster than the Eco-Cruise profile (after PaG, say), a lower speed limit ahead starts to bind
once reaching it needs this deceleration; the ego then slows at that nearly constant rate and meets the limit at
its sign without a jerk. On the profile the limit binds only from 0.6 x the comfort deceleration: the profile
obeys it, but its last stages before a lower limit can brake at the full comfort deceleration, which the
jerk-limited tracking reaches a little late [m/s^2]."""
CarFollowing = Literal["acc", "cacc", "eco-cacc", "auto"]


CLOSING_BRAKE_ONSET_MPS2 = 1.0
"""Car following also brakes at the constant deceleration that matches a slower lead's speed at the standstill
gap once that deceleration exceeds this: a kinematic guard for approaching a queue, which the linear spacing laws
answer late (they would then need the safety layer) [m/s^2]."""
CLOSING_STANDSTILL_GAP_M = 4.0
"""Gap the kinematic guard aims to keep when it matches the lead's speed [m]."""
CF_LABEL_MARGIN_MPS2 = 0.3
"""Car following is the active mode when its acceleration is within this of the road mode's (or below) [m/s^2]."""
CREEP_MAX_SPEED_MPS = 2.0
"""Top speed of the creep up to a STOP line after stopping short of it behind a queue [m/s]."""
CREEP_ACCEL_MPS2 = 0.8
"""Acceleration of that creep [m/s^2]."""


def closing_brake_mps2(speed_mps: float, lead_speed_mps: float, gap_m: float) -> float:
    """Constant acceleration that brings the ego to the lead's speed with ``CLOSING_STANDSTILL_GAP_M`` left
    (0 when not closing) [m/s^2]."""
    if speed_mps <= lead_speed_mps:
        return 0.0
    room = max(gap_m - CLOSING_STANDSTILL_GAP_M, 0.1)
    return -(speed_mps**2 - lead_speed_mps**2) / (2.0 * room)


def creep_accel_mps2(speed_mps: float, distance_to_line_m: float, params: ControllerParams) -> float:
    """Acceleration that creeps up to a stop line at walking pace and stops on it [m/s^2]."""
    room = max(distance_to_line_m - 0.25, 0.0)
    v_target = min(CREEP_MAX_SPEED_MPS, (2.0 * 0.5 * room) ** 0.5)
    a = (v_target - speed_mps) / 0.5
    a = min(max(a, -params.comfort_decel_mps2), CREEP_ACCEL_MPS2)
    return min(a, stop_accel_mps2(speed_mps, distance_to_line_m)) if distance_to_line_m < 3.0 else a


@dataclass(frozen=True)
class SignalTrustParams:
    """When the controller trusts the next signal's SPaT, and how it approaches a signal whose SPaT it does not
    trust."""

    max_spat_age_s: float = 1.0
    """SPaT older than this is not used: ten missed messages at SAE J2735's 10 Hz. A fixed-time program bridges
    such a gap; a longer one may hide a change of program [s]."""
    switch_tolerance_s: float = 0.2
    """Around a switch, the camera and SPaT (or a message and its own program) may disagree this long before
    the disagreement counts as a contradiction: two control periods, for the camera's latency and SPaT's
    0.1 s time resolution (J2735 TimeMark). Short, because a green announced early is caught only when it
    fails to appear: every 0.1 s here is 1-2 m of braking distance [s]."""
    spat_range_margin_m: float = 50.0
    """SPaT counts as missing only once the signal is this much closer than the V2I range
    (``ControllerParams.spat_range_m``): where exactly a link comes up is not known [m]."""
    fallback_brake_onset_mps2: float = 1.5
    """Without trusted SPaT and before the camera sees the light, the ego stays able to stop at the line: it
    brakes once stopping there needs this deceleration, below the 2 m/s^2 comfort limit so that the
    jerk-limited command keeps up [m/s^2]."""
    yellow_stop_decel_mps2: float = 3.0
    """On a yellow the camera sees (SPaT not trusted), the ego stops when that needs at most this constant
    deceleration: 10 ft/s^2, the deceleration of ITE's yellow-change interval formula [m/s^2]."""
    min_yellow_s: float = 3.0
    """Yellow duration assumed without trusted SPaT: the MUTCD minimum (section 4D.26) [s]."""
    yellow_go_margin_s: float = 0.5
    """Such a yellow is run only if the front reaches the line this long before the assumed yellow ends [s]."""
    red_guard_m: float = 0.05
    """The camera's red-light guard stops the front at least this far before the line [m]."""
    confirm_brake_decel_mps2: float = 8.0
    """Approaching a red on trusted SPaT, the ego keeps able to stop with this deceleration at the moment the
    camera can tell that an announced green has not come (the green's announced start plus
    ``switch_tolerance_s`` and one period): the midsize sedan's braking limit, so that the guard binds only
    when nothing else could stop in time. Pass-at-Green crosses 1 s after a green starts: the guard then
    binds above about 2 x 8 x (1 - 0.4) = 9.6 m/s [m/s^2]."""

    def __post_init__(self) -> None:
        for name in (
            "max_spat_age_s",
            "fallback_brake_onset_mps2",
            "yellow_stop_decel_mps2",
            "min_yellow_s",
            "confirm_brake_decel_mps2",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("switch_tolerance_s", "spat_range_margin_m", "yellow_go_margin_s", "red_guard_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class SignalStatus:
    """What the controller knows of the next signal at one step."""

    signal_id: str
    distance_m: float
    """Distance from the ego's front to the stop line (camera, else SPaT, else map) [m]."""
    trusted: bool
    """Whether its SPaT is used."""
    reason: str = ""
    """Why the SPaT is not trusted ("" when it is)."""
    perceived_state: SignalState | None = None
    """The light as the camera sees it, ``None`` when out of view."""
    yellow_seen_since_s: float | None = None
    """When the camera first saw the current yellow, ``None`` when not yellow or when it came into view
    yellow (start unknown) [s]."""


_NEXT_STATE: dict[SignalState, SignalState] = {"G": "Y", "Y": "R", "R": "G"}
"""The state each state switches to."""


def _program_states(msg: SpatMessage, t_s: float, tolerance_s: float) -> set[SignalState]:
    assert msg.program is not None
    return {msg.program.state_at(x)[0] for x in (t_s - tolerance_s, t_s, t_s + tolerance_s)}


def _program_allows(msg: SpatMessage, state: SignalState, t_s: float, tolerance_s: float) -> bool:
    """``state in _program_states(msg, t_s, tolerance_s)``, evaluated only as far as needed."""
    program = msg.program
    assert program is not None
    return (
        program.state_at(t_s)[0] == state
        or program.state_at(t_s - tolerance_s)[0] == state
        or program.state_at(t_s + tolerance_s)[0] == state
    )


def spat_self_consistent(msg: SpatMessage, tolerance_s: float) -> bool:
    """Whether a message's state agrees with its own broadcast program at its timestamp (within the
    tolerance); a message without a program is consistent by definition."""
    return msg.program is None or _program_allows(msg, msg.state, msg.timestamp_s, tolerance_s)


def _spat_predicts(msg: SpatMessage, state: SignalState, t_s: float, tolerance_s: float) -> bool:
    """``state in spat_predicted_states(msg, t_s, tolerance_s)``, without building the set."""
    if msg.program is not None:
        return _program_allows(msg, state, t_s, tolerance_s)
    if t_s >= msg.min_end_time_s - tolerance_s:
        after = _NEXT_STATE[msg.state]
        return state == msg.state or state == after
    return state == msg.state


def spat_predicted_states(msg: SpatMessage, t_s: float, tolerance_s: float) -> set[SignalState]:
    """The states a message allows for its signal at ``t_s``, within the tolerance: from the program when
    there is one, else the message's state and, near or after its end, the next state."""
    if msg.program is not None:
        return _program_states(msg, t_s, tolerance_s)
    states = {msg.state}
    if t_s >= msg.min_end_time_s - tolerance_s:
        states.add(_NEXT_STATE[msg.state])
    return states


def stoppable_accel_mps2(speed_mps: float, distance_m: float, dt_s: float, onset_mps2: float) -> float:
    """The constant deceleration (applied from now) that stops the front ``STOP_TARGET_BEFORE_LINE_M`` before a
    line, once it exceeds ``onset_mps2``; ``inf`` before (no constraint). At the target point: the stop within
    the period [m/s^2]."""
    v = max(speed_mps, 0.0)
    if v <= 0.0:
        return math.inf
    room = distance_m - STOP_TARGET_BEFORE_LINE_M
    if room <= 0.05:
        return -v / dt_s
    a = -v * v / (2.0 * room)
    return a if a < -onset_mps2 else math.inf


def can_stop_after_s(
    distance_m: float,
    speed_mps: float,
    accel_mps2: float,
    wait_s: float,
    dt_s: float,
    backup_decel_mps2: float,
    brake_decel_mps2: float,
) -> bool:
    """Whether, after one period at ``accel_mps2`` and then braking at ``backup_decel_mps2`` until ``wait_s``
    from now, the ego can still stop just before the line with ``brake_decel_mps2`` (reacting one period
    late)."""
    v1 = max(speed_mps + accel_mps2 * dt_s, 0.0)
    d = distance_m - 0.5 * (speed_mps + v1) * dt_s - STOP_TARGET_BEFORE_LINE_M
    tau = max(wait_s - dt_s, 0.0)
    t_brake = min(tau, v1 / backup_decel_mps2)
    v2 = v1 - backup_decel_mps2 * t_brake
    d -= 0.5 * (v1 + v2) * t_brake
    return d >= v2 * dt_s + v2 * v2 / (2.0 * brake_decel_mps2) - 1e-9


class SignalTrust:
    """Decides whether the next signal's SPaT may be used, and gives the modes a SPaT they can act on.

    Each step :meth:`assess` finds the next signal (the nearest of the map's, the camera's and the messages'),
    remembers the newest message of every signal (bridging lost messages while they are younger than
    ``max_spat_age_s``) and returns the observation the modes see with the signal's :class:`SignalStatus`:

    - trusted: the observation unchanged when its first message is the next signal's and fresh; else with the
      remembered message first (brought up to date from its program when it is old);
    - not trusted: a message built from what the camera sees (no program, no timing: a green may end at any
      moment), or a red while the light is out of view.

    A contradiction (a message against its own program, or against the camera) makes the signal's SPaT
    untrusted for the rest of the run; a missing or old message only while it lasts.
    """

    def __init__(self, params: SignalTrustParams, spat_range_m: float, control_period_s: float) -> None:
        self.params = params
        self.spat_range_m = spat_range_m
        self.control_period_s = control_period_s
        self.reset()

    def reset(self) -> None:
        """Forget every message, contradiction and yellow."""
        self._memory: dict[str, tuple[SpatMessage, float]] = {}
        self._contradicted: dict[str, str] = {}
        self._last_seen: dict[str, SignalState | None] = {}
        self._yellow_since: dict[str, float | None] = {}

    @property
    def contradicted(self) -> dict[str, str]:
        """Signals whose SPaT contradicted itself or the camera, with the reason."""
        return dict(self._contradicted)

    def _track_yellow(self, signal_id: str, seen: SignalState | None, t_s: float) -> float | None:
        prev = self._last_seen.get(signal_id)
        self._last_seen[signal_id] = seen
        if seen != "Y":
            self._yellow_since.pop(signal_id, None)
            return None
        if prev != "Y":
            # seen switching from green: it began within the last period; else its start is unknown
            self._yellow_since[signal_id] = t_s - self.control_period_s if prev == "G" else None
        return self._yellow_since.get(signal_id)

    def _up_to_date(self, msg: SpatMessage, t_s: float) -> SpatMessage:
        if msg.program is None or t_s - msg.timestamp_s <= 0.5 * self.control_period_s:
            return msg
        state, end_s = msg.program.state_at(t_s)
        return replace(msg, state=state, min_end_time_s=end_s, likely_end_time_s=end_s)

    def assess(self, obs: Observation) -> tuple[Observation, SignalStatus | None]:
        """The observation the modes see, and the next signal's status (``None`` when no signal is near)."""
        p = self.params
        t = obs.t_s
        seen = obs.perceived_signal
        ahead: dict[str, float] = {}
        if obs.next_signal is not None:
            ahead[obs.next_signal.id] = obs.next_signal.distance_m
        for m in obs.spat:
            self._memory[m.signal_id] = (m, obs.s_m)
            ahead.setdefault(m.signal_id, m.distance_m)
        if seen is not None:
            ahead.setdefault(seen.signal_id, seen.distance_m)
        if obs.next_signal is None:  # no map: the remembered messages tell where the signals are
            for sid, (m, s_rx) in self._memory.items():
                ahead.setdefault(sid, m.distance_m - (obs.s_m - s_rx))
        # the nearest signal ahead (the first of equals)
        nearest: str | None = None
        nearest_m = math.inf
        for k, dist in ahead.items():
            if dist >= 0.0 and (nearest is None or dist < nearest_m):
                nearest, nearest_m = k, dist
        if nearest is None:
            return obs, None
        sid = nearest
        msg = next((m for m in obs.spat if m.signal_id == sid), None)
        if seen is not None and seen.signal_id == sid:
            d = seen.distance_m
        elif msg is not None:
            d = msg.distance_m
        else:
            d = nearest_m
        if msg is None and sid in self._memory:
            m, s_rx = self._memory[sid]
            msg = replace(m, distance_m=m.distance_m - (obs.s_m - s_rx))
        seen_state = seen.state if seen is not None and seen.signal_id == sid else None
        yellow_since = self._track_yellow(sid, seen_state, t)
        reason = self._contradicted.get(sid, "")
        tol = p.switch_tolerance_s
        if not reason and msg is not None:
            if not spat_self_consistent(msg, tol):
                reason = self._contradicted[sid] = f"SPaT state {msg.state} contradicts its own program"
            elif seen_state is not None and not _spat_predicts(msg, seen_state, t, tol):
                reason = self._contradicted[sid] = f"the camera sees {seen_state}, SPaT says {msg.state}"
        if not reason:
            if msg is None:
                if d > self.spat_range_m - p.spat_range_margin_m and seen_state is None:
                    return obs, None  # not within V2I range yet
                reason = "no SPaT received"
            elif t - msg.timestamp_s > p.max_spat_age_s + 1e-9:
                reason = f"SPaT {t - msg.timestamp_s:.1f} s old"
        status = SignalStatus(sid, d, not reason, reason, seen_state, yellow_since)
        further = tuple(m for m in obs.spat if m.signal_id != sid and m.distance_m > d)
        if not reason:
            assert msg is not None
            use = self._up_to_date(msg, t)
            if obs.spat and obs.spat[0] is msg and use is msg:
                return obs, status
            return replace(obs, spat=(replace(use, distance_m=d), *further)), status
        state: SignalState = seen_state if seen_state is not None else "R"
        end_s = math.inf
        if state == "G":
            end_s = t  # a green of unknown timing may end at any moment
        elif state == "Y":
            end_s = t if yellow_since is None else max(t, yellow_since + p.min_yellow_s)
        synth = SpatMessage(sid, d, state, end_s, end_s, program=None, timestamp_s=t)
        return replace(obs, spat=(synth, *further)), status


@dataclass(frozen=True)
class ControllerConfig:
    """Which modes a case lets the controller use."""

    stop_at_all_signals: bool = False
    """The paper's case 1: the Eco-Cruise profile stops at every signal; no SPaT-based modes."""
    v2i: bool = True
    """Pass-at-Green, Eco-Approach, Eco-Departure and Eco-Stop."""
    car_following: CarFollowing | None = None
    """Car following with one fixed mode, or ``"auto"`` (Figure 7's choice by the lead's V2V and behaviour)."""
    lane_change: bool = False
    """Lane Change mode for erratic or slow leaders."""
    follow_enter_gap_m: float = 50.0
    """Car following starts when the lead is closer than this (the paper's section 4) [m]."""
    follow_exit_gap_m: float = 60.0
    """Car following ends when the lead is farther than this (hysteresis) [m]."""
    transition_trigger_mps: float = 1.0
    """A return to Eco-Cruise with a speed difference above this uses the Transition State [m/s]."""
    transition_done_mps: float = 0.3
    """The Transition State ends early when the speed is this close to the Eco-Cruise speed [m/s]."""
    transition_gain_per_s: float = 1.0
    """Feedback gain tracking the Transition State's speed [1/s]."""
    lane_change_min_distance_to_intersection_m: float = 80.0
    """No lane change is started closer than this to a signal or STOP sign [m]."""
    signal_trust: SignalTrustParams = field(default_factory=SignalTrustParams)
    """When SPaT is trusted, and the approach to a signal whose SPaT is not."""


@dataclass(frozen=True)
class MandatoryStop:
    """A place where the ego must come to a full stop: a signal (case 1), a STOP sign (case 1), the route's end."""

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


@dataclass
class HighLevelController:
    """The state machine of Figures 6, 7 and 9 (see the module docstring)."""

    reference: SpeedReference
    """The Eco-Cruise DP profile."""
    params: ControllerParams
    vehicle: VehicleParams
    config: ControllerConfig = field(default_factory=ControllerConfig)
    stops: tuple[MandatoryStop, ...] = ()
    """Mandatory stops the controller handles itself (case 1's signals and STOP sign, and the route's end)."""
    log: list[ModeLogEntry] = field(default_factory=list)
    safety_log: list[dict[str, float | str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        p, v, ref = self.params, self.vehicle, self.reference
        self.eco_cruise = EcoCruise(ref, p)
        w = p.time_weight_g_per_s
        self.pag = PassAtGreen(p, v, ref, pag=PassAtGreenParams(time_weight_g_per_s=w))
        self.eco_approach = EcoApproach(p, v)
        self.eco_departure = EcoDeparture(p, v, ref, departure=EcoDepartureParams(time_weight_g_per_s=w))
        self.eco_stop = EcoStop(p, v, stop=EcoStopParams(time_weight_g_per_s=w))
        self.acc = AccMode(p, v, reference=ref)
        self.cacc = CaccMode(p, v, reference=ref)
        self.eco_cacc = EcoCaccMode(p, v, reference=ref)
        self.monitor = LeaderMonitor(p)
        self.lane_mode = LaneChangeMode(p, v, reference=ref)
        self.gap_params = GapAcceptanceParams()
        self.safety = SafetyLayer(p, v)
        self.signal_trust = SignalTrust(self.config.signal_trust, p.spat_range_m, p.control_period_s)
        self.reset()

    # ---- bookkeeping -------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new run."""
        for m in (
            self.pag,
            self.eco_approach,
            self.eco_departure,
            self.eco_stop,
            self.acc,
            self.cacc,
            self.eco_cacc,
            self.monitor,
        ):
            m.reset()
        self.lane_mode.cancel()
        self.signal_trust.reset()
        self._signal_status: SignalStatus | None = None
        self._fallback_signal: str | None = None
        self._yellow_run: dict[str, bool] = {}
        self._stop_idx = 0
        self._stop_state: _StopState | None = None
        self._mode = "start"
        self._a_prev = 0.0
        self._road_phase = "cruise"
        """cruise | pag | approach | departure | departure-dp | eco-stop"""
        self._signal_id: str | None = None
        self._stop_sign_done: str | None = None
        self._crossing_stop_sign: str | None = None
        self._transition: TransitionState | None = None
        self._following = False
        self._cf_mode_name: str | None = None
        self.log.clear()
        self.safety_log.clear()

    @property
    def mode(self) -> str:
        """The active mode."""
        return self._mode

    def _set_mode(self, obs: Observation, mode: str, reason: str) -> None:
        if mode != self._mode:
            self.log.append(ModeLogEntry(obs.t_s, obs.s_m, self._mode, mode, reason))
            self._mode = mode

    # ---- mandatory stops (case 1, route end) ---------------------------------------------------------------------
    def _next_stop(self, s_m: float) -> MandatoryStop | None:
        if self._stop_state is not None:
            return self._stop_state.stop
        while self._stop_idx < len(self.stops):
            st = self.stops[self._stop_idx]
            if st.position_m > s_m - 1.0:
                return st
            self._stop_idx += 1
        return None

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

    def _mandatory(self, obs: Observation) -> tuple[float, str, str, bool, float] | None:
        """(accel, mode, reason, emergency, v_ref) while a mandatory stop is being made, else None."""
        stop = self._next_stop(obs.s_m)
        if stop is None:
            return None
        d = stop.position_m - obs.s_m
        st = self._stop_state
        zone = obs.speed_mps**2 / (2 * self.params.comfort_decel_mps2) + STOPPING_ZONE_EXTRA_M
        if st is None and d <= zone and self.reference.speed_at(obs.s_m + min(d, 5.0)) < obs.speed_mps + 0.5:
            st = self._stop_state = _StopState(stop)
        if st is None:
            return None
        if st.stopped_since_s is None and obs.speed_mps < STOPPED_SPEED_MPS and d < 0.6:
            st.stopped_since_s = obs.t_s
        if st.stopped_since_s is None:
            a = stop_accel_mps2(obs.speed_mps, d)
            rec = self.eco_cruise.update(obs, horizon_m=max(d, 0.01))
            a = min(a, rec.accel_mps2) if d > 1.0 else a
            return a, "eco-cruise", f"stopping at {stop.kind} {stop.id}", True, rec.speed_mps
        if not self._release_ok(obs, st):
            return (
                -self.params.comfort_decel_mps2,
                "stop-wait",
                f"waiting at {stop.kind} {stop.id}",
                True,
                0.0,
            )
        self._stop_state = None
        self._stop_idx += 1
        if stop.kind == "stop_sign":
            self._crossing_stop_sign = stop.id
        return None

    def _horizon_m(self, obs: Observation) -> float | None:
        nxt = self._next_stop(obs.s_m + 0.01)
        return None if nxt is None else max(nxt.position_m - obs.s_m, 0.01)

    # ---- road modes (Figure 6) -----------------------------------------------------------------------------------
    def _cruise(self, obs: Observation, reason: str) -> tuple[float, str, str, float]:
        tr = self._transition
        if tr is not None:
            v_ec = float(self.reference.speed_at(obs.s_m))
            if tr.done(obs.t_s) or abs(obs.speed_mps - v_ec) < self.config.transition_done_mps:
                self._transition = None
            else:
                v_tr = tr.speed_at(obs.t_s)
                a = tr.accel_at(obs.t_s) + self.config.transition_gain_per_s * (v_tr - obs.speed_mps)
                mode = "speed-up" if tr.is_speed_up else "speed-down"
                return (
                    a,
                    mode,
                    f"Transition State from {tr.v_trig_mps:.1f} to {tr.v_target_mps:.1f} m/s",
                    v_tr,
                )
        rec = self.eco_cruise.update(obs, horizon_m=self._horizon_m(obs))
        return rec.accel_mps2, "eco-cruise", reason, rec.speed_mps

    def _begin_transition(self, obs: Observation) -> None:
        v_ec = float(self.reference.speed_at(obs.s_m))
        if abs(obs.speed_mps - v_ec) > self.config.transition_trigger_mps:
            self._transition = TransitionState(obs.speed_mps, v_ec, obs.t_s)
        else:
            self._transition = None

    def _v2i(self, obs: Observation) -> tuple[float, str, str, float, bool]:
        """(accel, mode, reason, v_ref, cross_junction) of the V2I layer."""
        msg = obs.spat[0] if obs.spat else None
        sign = obs.next_stop_sign
        cross = False
        if self._crossing_stop_sign is not None:
            if sign is None or sign.id != self._crossing_stop_sign or sign.distance_m < -5.0:
                self._crossing_stop_sign = None
            else:
                cross = True
        # -- Eco-Departure in progress (after a red light or a STOP sign)
        if self._road_phase == "departure":
            pag_first = msg is not None and msg.signal_id != self._signal_id
            if not pag_first:
                rec = self.eco_departure.update(obs)
                if self.eco_departure.finished(obs.t_s):
                    self._road_phase = "cruise"
                    self._begin_transition(obs)
                else:
                    return rec.accel_mps2, "eco-departure", rec.reason, rec.speed_mps, cross
            else:
                self._road_phase = "cruise"
        if self._road_phase == "departure-dp":
            v_ec = float(self.reference.speed_at(obs.s_m))
            ramp_done = float(self.reference.accel_at(obs.s_m)) <= 0.05 and obs.speed_mps >= v_ec - 0.3
            if ramp_done or (msg is not None and msg.distance_m < 150.0):
                self._road_phase = "cruise"
            else:
                rec = self.eco_cruise.update(obs, horizon_m=self._horizon_m(obs))
                return (
                    rec.accel_mps2,
                    "eco-departure",
                    "DP departure from the STOP sign",
                    rec.speed_mps,
                    cross,
                )
        # -- STOP sign from the map, nearer than the next signal
        sign_first = sign is not None and (msg is None or sign.distance_m < msg.distance_m)
        if sign is not None and sign.id == self._stop_sign_done:
            sign_first = False
        if sign_first and sign is not None:
            rec = self.eco_stop.update(obs)
            if self.eco_stop.ready_to_depart:
                if obs.junction_clear:
                    self._stop_sign_done = sign.id
                    self._crossing_stop_sign = sign.id
                    # Eco-Departure along the DP profile, which starts from rest at the sign (the paper's DP
                    # Eco-Departure)
                    self._road_phase = "departure-dp"
                    rec = self.eco_cruise.update(obs, horizon_m=self._horizon_m(obs))
                    return (
                        rec.accel_mps2,
                        "eco-departure",
                        "STOP sign: the junction is clear",
                        rec.speed_mps,
                        True,
                    )
                hold = -self.params.comfort_decel_mps2
                return hold, "eco-stop", "STOP sign: waiting for the junction", 0.0, False
            if rec.active:
                self._road_phase = "eco-stop"
                if obs.speed_mps < CREEP_MAX_SPEED_MPS and sign.distance_m > self.eco_stop.sp.stopped_zone_m:
                    # stopped short of the line (behind a queue that has since moved on): creep up to it
                    a = creep_accel_mps2(obs.speed_mps, sign.distance_m, self.params)
                    return a, "eco-stop", f"creeping up to STOP sign {sign.id}", obs.speed_mps, cross
                return rec.accel_mps2, "eco-stop", rec.reason, rec.speed_mps, cross
        # -- a signal in SPaT range
        if msg is not None and msg.distance_m > 0.0:
            if msg.signal_id != self._signal_id:
                self._signal_id = msg.signal_id
                self.pag.reset()
                self.eco_approach.reset()
            status = self._signal_status
            if status is not None and not status.trusted and status.signal_id == msg.signal_id:
                a, mode, reason, v_ref = self._signal_fallback(obs, status)
                return a, mode, reason, v_ref, cross
            if self._fallback_signal == msg.signal_id:
                # SPaT is back for a signal approached without it: plan afresh
                self._fallback_signal = None
                self.pag.reset()
                self.eco_approach.reset()
            if self._road_phase == "approach" and self.eco_approach.stopped_at_line(obs):
                if msg.state == "G":
                    self._road_phase = "departure"
                    self.eco_departure.reset()
                    rec = self.eco_departure.update(obs)
                    return rec.accel_mps2, "eco-departure", "green: Eco-Departure", rec.speed_mps, cross
                rec = self.eco_approach.update(obs)
                return rec.accel_mps2, "eco-approach", rec.reason, 0.0, cross
            pag = self.pag.update(obs)
            if pag.active:
                self._road_phase = "pag"
                return pag.accel_mps2, "pass-at-green", pag.reason, pag.speed_mps, cross
            rec = self.eco_approach.update(obs)
            self._road_phase = "approach"
            return rec.accel_mps2, "eco-approach", rec.reason, rec.speed_mps, cross
        # -- nothing ahead: back to Eco-Cruise (through the Transition State after a manoeuvre)
        if self._road_phase in ("pag", "approach", "eco-stop"):
            self._begin_transition(obs)
            self._road_phase = "cruise"
        a, mode, reason, v_ref = self._cruise(obs, "no signal or STOP sign ahead")
        return a, mode, reason, v_ref, cross

    def _yellow_run_ok(self, obs: Observation, status: SignalStatus) -> bool:
        """Whether to run a yellow the camera sees (SPaT not trusted); decided once per yellow: stop when that
        needs at most ``yellow_stop_decel_mps2``; else go when the front reaches the line well before the
        assumed yellow ends; else stop if the brakes can, go if not."""
        sid = status.signal_id
        if sid in self._yellow_run:
            return self._yellow_run[sid]
        tp = self.config.signal_trust
        v = max(obs.speed_mps, 0.0)
        room = status.distance_m - STOP_TARGET_BEFORE_LINE_M
        need = v * v / (2.0 * room) if room > 0.05 else math.inf
        since = status.yellow_seen_since_s
        left_s = since + tp.min_yellow_s - obs.t_s if since is not None else 0.0
        if need <= tp.yellow_stop_decel_mps2:
            go = False
        elif v > 0.1 and status.distance_m / v <= left_s - tp.yellow_go_margin_s:
            go = True
        else:
            go = need > 0.9 * self.params.max_brake_decel_mps2
        self._yellow_run[sid] = go
        return go

    def _green_confirm_cap_mps2(self, obs: Observation, a_mps2: float) -> float:
        """``a_mps2``, or the comfort deceleration when ``a_mps2`` would leave the ego unable to stop for a red
        whose announced end does not come.

        Approaching a red on trusted SPaT, the camera tells only at the announced green's start (plus the
        tolerance) whether the green came; if not, the ego must still be able to stop, with
        ``confirm_brake_decel_mps2``. The filter lets a command through while braking at the comfort limit from
        the next period on would keep that possible, and brakes at the comfort limit when not: the least
        intervention that keeps a way out."""
        status = self._signal_status
        if status is None or not status.trusted or status.perceived_state == "G" or not obs.spat:
            return a_mps2
        msg = obs.spat[0]
        if msg.signal_id != status.signal_id:
            return a_mps2
        t, v, d = obs.t_s, max(obs.speed_mps, 0.0), status.distance_m
        if msg.state == "R":
            t_green = max(msg.min_end_time_s, msg.likely_end_time_s)
        elif msg.state == "Y" and msg.program is not None:
            if v > 0.1 and t + d / v <= msg.min_end_time_s:
                return a_mps2  # crossing within the yellow: Pass-at-Green's yellow rule
            t_green = msg.program.state_at(msg.min_end_time_s + 1e-6)[1]
        else:
            return a_mps2
        tp = self.config.signal_trust
        dt = self.params.control_period_s
        wait_s = t_green + tp.switch_tolerance_s + dt - t
        if not math.isfinite(wait_s) or wait_s <= 0.0:
            return a_mps2
        b_c = self.params.comfort_decel_mps2
        b = tp.confirm_brake_decel_mps2
        if can_stop_after_s(d, v, a_mps2, wait_s, dt, b_c, b):
            return a_mps2
        return min(a_mps2, -b_c)

    def _signal_fallback(self, obs: Observation, status: SignalStatus) -> tuple[float, str, str, float]:
        """(accel, mode, reason, v_ref) at a signal whose SPaT is not trusted: only plans that can stop.

        ``obs.spat[0]`` is :class:`SignalTrust`'s message built from the camera. Stopped at the line: wait until
        the camera sees green, then Eco-Departure. Green (or a yellow too late to stop for): pass. Red or a
        yellow to stop for: an Eco-Approach stop. Light out of view: Eco-Cruise, braking as needed to stay able
        to stop at the line.
        """
        sid, d, seen = status.signal_id, status.distance_m, status.perceived_state
        if self._fallback_signal != sid:
            self._fallback_signal = sid
            self.pag.reset()
            self.eco_approach.reset()
        if seen != "Y":
            self._yellow_run.pop(sid, None)
        why = f"SPaT of {sid} not trusted ({status.reason})"
        dt = self.params.control_period_s
        self._road_phase = "approach"
        if obs.speed_mps < self.params.stop_speed_mps and 0.0 <= d <= self.eco_approach.ap.stopped_zone_m:
            if seen == "G":
                self._road_phase = "departure"
                self.eco_departure.reset()
                rec = self.eco_departure.update(obs)
                return rec.accel_mps2, "eco-departure", f"{why}: the camera sees green", rec.speed_mps
            a = standstill_accel_mps2(obs.speed_mps, dt, self.params.comfort_decel_mps2)
            return a, "eco-approach", f"{why}: waiting for the camera to see green", 0.0
        if seen == "G" or (seen == "Y" and self._yellow_run_ok(obs, status)):
            a, _, _, v_ref = self._cruise(obs, "")
            light = "green" if seen == "G" else "a yellow too late to stop for"
            return a, "cautious-approach", f"{why}: the camera sees {light}: passing", v_ref
        if seen is not None:
            rec = self.eco_approach.update(obs)
            light = "red" if seen == "R" else "yellow"
            # beyond the comfort limit (caught late by a wrong SPaT): the constant deceleration that stops on
            # the line, up to the braking limit, rather than the approach's jerk-limited emergency profile
            a_stop = stoppable_accel_mps2(obs.speed_mps, d, dt, self.params.comfort_decel_mps2)
            if math.isfinite(a_stop):
                return a_stop, "eco-approach", f"{why}: the camera sees {light}: braking hard", 0.0
            return (
                rec.accel_mps2,
                "eco-approach",
                f"{why}: the camera sees {light}: {rec.reason}",
                rec.speed_mps,
            )
        a, _, _, v_ref = self._cruise(obs, "")
        a_stop = stoppable_accel_mps2(
            obs.speed_mps, d, dt, self.config.signal_trust.fallback_brake_onset_mps2
        )
        return min(a, a_stop), "cautious-approach", f"{why}: light out of view: staying able to stop", v_ref

    # ---- car following and lane change (Figure 7) ----------------------------------------------------------------
    def _car_following(self, obs: Observation) -> tuple[float, str, str] | None:
        cf = self.config.car_following
        lead = obs.lead
        if cf is None or lead is None:
            self._following = False
            return None
        limit = self.config.follow_exit_gap_m if self._following else self.config.follow_enter_gap_m
        if lead.gap_m > limit:
            self._following = False
            return None
        self._following = True
        if cf == "auto":
            assess = self.monitor.last
            if v2v_accel_mps2(lead, self.cacc.params.max_v2v_age_s) is None:
                mode = self.acc  # no V2V acceleration, or one too old to use: ACC
            elif assess is not None and assess.erratic:
                mode = self.eco_cacc
            else:
                mode = self.cacc
        else:
            mode = {"acc": self.acc, "cacc": self.cacc, "eco-cacc": self.eco_cacc}[cf]
        if mode.name != self._cf_mode_name:
            mode.reset()
            self._cf_mode_name = mode.name
        rec = mode.update(obs)
        return rec.accel_mps2, mode.name, f"lead {lead.id} at {lead.gap_m:.1f} m ({rec.reason})"

    def _near_intersection(self, obs: Observation) -> bool:
        d = self.config.lane_change_min_distance_to_intersection_m
        if obs.spat and obs.spat[0].distance_m < d:
            return True
        return obs.next_stop_sign is not None and -5.0 < obs.next_stop_sign.distance_m < d

    def _lane_change(self, obs: Observation, v_ref: float) -> tuple[float, int, str] | None:
        if not self.config.lane_change:
            return None
        lm = self.lane_mode
        if lm.state == "changing":
            rec = lm.update(obs)
            if lm.state == "changing":
                return rec.accel_mps2, lm.requested_lane_change, rec.reason
            return None
        assess = self.monitor.last
        if assess is None or not (assess.erratic or assess.slow) or self._near_intersection(obs):
            return None
        decision = decide_lane_change(obs, self.gap_params, v_ref, leader_erratic=assess.erratic)
        if decision.direction == 0:
            return None
        lm.begin(decision.direction, obs)
        rec = lm.update(obs)
        if lm.state != "changing":
            return None
        why = "erratic" if assess.erratic else "slow"
        return rec.accel_mps2, lm.requested_lane_change, f"{why} leader: changing lanes ({rec.reason})"

    # ---- the step -------------------------------------------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        """The command for this control step."""
        obs, self._signal_status = self.signal_trust.assess(obs)
        cross = False
        emergency = False
        mand = self._mandatory(obs)
        if mand is not None:
            a_road, mode, reason, emergency, v_ref = mand
        elif self.config.stop_at_all_signals or not self.config.v2i:
            if self._crossing_stop_sign is not None:
                sign = obs.next_stop_sign
                cross = sign is not None and sign.id == self._crossing_stop_sign and sign.distance_m > -5.0
                if not cross:
                    self._crossing_stop_sign = None
            a_road, mode, reason, v_ref = self._cruise(obs, "following the DP profile")
        else:
            a_road, mode, reason, v_ref, cross = self._v2i(obs)
        dt = self.params.control_period_s
        a = a_road
        if self.config.car_following is not None and obs.lead is not None:
            self.monitor.update(obs, reference_speed_mps=v_ref if v_ref == v_ref else None)
        lane_change = 0
        lc = (
            self._lane_change(obs, float(self.reference.speed_at(obs.s_m)))
            if self.config.lane_change
            else None
        )
        if lc is not None:
            a_lc, lane_change, why = lc
            if a_lc < a:
                a, mode, reason = a_lc, "lane-change", why
            elif mode in ("eco-cruise", "speed-up", "speed-down"):
                mode, reason = "lane-change", why
        cf = self._car_following(obs)
        if cf is not None and cf[0] < a + CF_LABEL_MARGIN_MPS2:
            # car following owns the mode while it binds or nearly binds (no label chattering between
            # two almost equal commands); the command is the lower of the two
            a, mode, reason = min(a, cf[0]), cf[1], cf[2]
        if cf is not None and obs.lead is not None:
            a_kin = closing_brake_mps2(obs.speed_mps, obs.lead.speed_mps, obs.lead.gap_m)
            if a_kin < -CLOSING_BRAKE_ONSET_MPS2 and a_kin < a:
                a, mode, reason = a_kin, cf[1], f"braking behind slower lead {obs.lead.id}"
        if not emergency:
            # comfort: acceleration rises at most at the jerk limit; it falls faster (2.5x) when a mode brakes,
            # and at once when a mode asks for more than the comfort deceleration
            j = self.params.jerk_limit_mps3 * dt
            if a > self._a_prev + j:
                a = self._a_prev + j
            elif a < self._a_prev - 2.5 * j and a > -self.params.comfort_decel_mps2:
                a = self._a_prev - 2.5 * j
        # ready for an announced green that does not come (a SPaT whose timing is off)
        a_confirm = self._green_confirm_cap_mps2(obs, a)
        if a_confirm < a:
            a = a_confirm
            reason = f"{reason}; ready to stop if the announced green does not come"
        # hard constraints from the map: never above the speed limit, here or where it drops ahead
        a = min(a, (obs.speed_limit_mps - obs.speed_mps) / dt)
        if obs.next_speed_limit_mps is not None and obs.next_speed_limit_mps < obs.speed_mps:
            d = obs.next_speed_limit_distance_m - obs.speed_mps * dt
            a_req = (obs.next_speed_limit_mps**2 - obs.speed_mps**2) / (2.0 * max(d, 0.05))
            above_profile = obs.speed_mps > float(self.reference.speed_at(obs.s_m)) + 0.5
            onset = SPEED_LIMIT_BRAKE_ONSET_MPS2 if above_profile else 0.6 * self.params.comfort_decel_mps2
            if a_req < -onset:
                # never ask for more than reaching the new limit within one period
                a = min(a, max(a_req, (obs.next_speed_limit_mps - obs.speed_mps) / dt))
        # never enter on red: whatever a mode or SPaT says, stop before a line the camera sees red
        seen = obs.perceived_signal
        if seen is not None and seen.state == "R" and seen.distance_m >= 0.0:
            a_red = line_guard_accel_mps2(
                obs.speed_mps,
                a,
                seen.distance_m,
                dt,
                self.config.signal_trust.red_guard_m,
                self.params.max_brake_decel_mps2,
            )
            if a_red < a:
                a, reason = a_red, f"the camera sees {seen.signal_id} red: stopping before the line"
        safe = self.safety.apply(obs, a)
        if safe.overridden:
            self.safety_log.append(
                {"t_s": obs.t_s, "s_m": obs.s_m, "cause": safe.cause, "accel_mps2": safe.accel_mps2}
            )
            reason = f"safety override: {safe.cause}"
        a = safe.accel_mps2
        status = self._signal_status
        self._set_mode(obs, mode, reason)
        self._a_prev = a
        return Command(
            accel_mps2=a,
            mode=self._mode,
            lane_change=lane_change,
            cross_junction=cross,
            reason=reason,
            info={
                "v_ref_mps": v_ref,
                "safety_override": 1.0 if safe.overridden else 0.0,
                "spat_untrusted": 1.0 if status is not None and not status.trusted else 0.0,
            },
        )
