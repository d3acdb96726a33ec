"""Signal trust: whether the next signal's SPaT may be used, and the SPaT the modes then act on.

:class:`SignalTrust` decides each step whether the next signal's SPaT may be used: not when it is missing or older
than ``max_spat_age_s``, nor (for the rest of the approach) once it contradicts its own program or what the camera
sees (``Observation.perceived_signal``). The helpers below also serve the V2I room's fallback approach and the
limit chain's readiness for an announced green that does not come.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ecodrive.control.stopping import MIN_STOP_ROOM_M, STOP_TARGET_BEFORE_LINE_M
from ecodrive.control.types import Observation, SignalState, SpatMessage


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
    if room <= MIN_STOP_ROOM_M:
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
