"""The junctions ahead as the ego sees them in SUMO: traffic lights (the state, the end of the state and the
program of each signal ahead, from SUMO's own definition of its traffic-light systems, TLS) and all-way stops
(whether SUMO's right of way gives the ego its turn, :func:`junction_clear`).

:class:`SignalReader` turns SUMO's ``vehicle.getNextTLS`` into :class:`~ecodrive.sim.backend.SignalView`s. It
caches what does not change: each link's program (phase durations and the link's state in each phase, with the
program as one green/yellow/red cycle when it is one), whether a TLS runs a fixed-time program, the phase and next
switch of a fixed-time TLS until that switch, and the view of a link for the same SUMO state. SUMO switches a light
at the start of the step that begins at the switch time, so the view of a pending switch is already the next
phase's (the view equals :meth:`ecodrive.route.Signal.state_at`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ecodrive.control.types import SignalProgram, SignalState
from ecodrive.sim.backend import EGO_ID, SignalView

LINK_STATE: dict[str, SignalState] = {
    "G": "G", "g": "G", "O": "G", "o": "G",
    "y": "Y", "Y": "Y",
    "r": "R", "R": "R", "u": "R", "s": "R",
}  # fmt: skip
"""SUMO link state -> the ego's signal state (``u`` is red-yellow, ``s`` a right-on-red stop: both red)."""


@dataclass(frozen=True)
class _LinkProgram:
    """A TLS program seen from one link: phase durations and the link's state in each."""

    durations_s: tuple[float, ...]
    """Duration of each phase [s]."""
    states: tuple[SignalState, ...]
    """The link's state in each phase."""
    program: SignalProgram | None
    """The program as green/yellow/red and offset, when it is one such cycle."""


class SignalReader:
    """The signals ahead of the ego in one SUMO run (create one per run: it caches the run's programs).

    ``stop_line_m`` maps a signal id to its eastbound stop line [m along the route]; in the GUI (``gui``) a user
    may change a program, so no TLS is taken for fixed-time.
    """

    def __init__(self, stop_line_m: dict[str, float], gui: bool = False) -> None:
        self.stop_line_m = stop_line_m
        """Signal id -> eastbound stop line [m]."""
        self.gui = gui
        """Whether SUMO runs in its GUI."""
        self._t_s = 0.0
        self._link_programs: dict[tuple[str, int], _LinkProgram] = {}
        self._memo: dict[tuple[Any, ...], tuple[str, SignalState, float, SignalProgram | None]] = {}
        """(tls, link, state char, next switch, phase, switch pending) -> (id, state, end of state, program)."""
        self._timing: dict[str, tuple[float, Any, Any]] = {}
        """TLS id -> (next switch [s], SUMO's next switch and phase) of a fixed-time TLS, valid until then."""
        self._fixed: dict[str, bool] = {}
        """TLS id -> whether it runs a fixed-time program."""

    def views(self, c: Any, next_tls: Any, x_m: float, t_s: float) -> tuple[SignalView, ...]:
        """The signals ahead at time ``t_s`` from SUMO's ``getNextTLS`` of the ego at ``x_m``; distances are
        horizontal, like ``s_m``."""
        self._t_s = t_s
        out = []
        tls = c.trafficlight
        memo = self._memo
        timing = self._timing
        for tls_id, link_index, dist, state_char in next_tls:
            known = timing.get(tls_id)
            if known is not None and t_s + 1e-6 < known[0]:
                raw_switch, raw_phase = known[1], known[2]
            else:
                raw_switch = tls.getNextSwitch(tls_id)
                raw_phase = tls.getPhase(tls_id)
                if self._fixed_time(c, tls_id):
                    # a fixed-time program keeps its phase and next switch until that switch
                    timing[tls_id] = (float(raw_switch), raw_switch, raw_phase)
            # what follows depends on the time only through whether the switch is pending now
            key = (tls_id, link_index, state_char, raw_switch, raw_phase, float(raw_switch) <= t_s + 1e-6)
            got = memo.get(key)
            if got is None:
                got = memo[key] = self._signal_state(c, tls_id, link_index, state_char, raw_switch, raw_phase)
            sid, state, next_switch, program = got
            stop_line = self.stop_line_m.get(sid)
            distance = stop_line - x_m if stop_line is not None else float(dist)
            out.append(SignalView(sid, distance, state, next_switch, program))
        return tuple(out)

    def _signal_state(
        self, c: Any, tls_id: Any, link_index: Any, state_char: str, raw_switch: Any, raw_phase: Any
    ) -> tuple[str, SignalState, float, SignalProgram | None]:
        """(signal id, state, absolute end of the state, program) of one link of a TLS now."""
        state = LINK_STATE.get(state_char, "R")
        prog = self._link_program(c, tls_id, int(link_index))
        next_switch = float(raw_switch)
        phase = int(raw_phase)
        n = len(prog.durations_s)
        if n and next_switch <= self._t_s + 1e-6:
            # SUMO switches a light at the start of the step that begins at the switch time: the state the ego
            # meets over the next step is already the next phase's (so the view equals Signal.state_at(t)).
            phase = (phase + 1) % n
            state = prog.states[phase]
            next_switch += prog.durations_s[phase]
        if n and prog.states[phase % n] == state:
            for k in range(1, n):
                if prog.states[(phase + k) % n] != state:
                    break
                next_switch += prog.durations_s[(phase + k) % n]
        return str(tls_id), state, next_switch, prog.program

    def _fixed_time(self, c: Any, tls_id: str) -> bool:
        """Whether a TLS runs a fixed-time ("static") program (not in the GUI, where a user may change it)."""
        fixed = self._fixed.get(tls_id)
        if fixed is None:
            tls = c.trafficlight
            program_id = tls.getProgram(tls_id)
            logics = [lg for lg in tls.getAllProgramLogics(tls_id) if lg.programID == program_id]
            fixed = bool(logics) and int(logics[0].type) == 0 and not self.gui
            self._fixed[tls_id] = fixed
        return fixed

    def _link_program(self, c: Any, tls_id: str, link_index: int) -> _LinkProgram:
        """The active program of a TLS for one link, from SUMO's own definition (cached, being static)."""
        key = (tls_id, link_index)
        if key in self._link_programs:
            return self._link_programs[key]
        tls = c.trafficlight
        program_id = tls.getProgram(tls_id)
        logics = [lg for lg in tls.getAllProgramLogics(tls_id) if lg.programID == program_id]
        if not logics:
            prog = _LinkProgram((), (), None)
        else:
            phases = logics[0].phases
            durations = tuple(float(p.duration) for p in phases)
            states: tuple[SignalState, ...] = tuple(LINK_STATE.get(p.state[link_index], "R") for p in phases)
            prog = _LinkProgram(durations, states, self._program(c, tls_id, durations, states))
        self._link_programs[key] = prog
        return prog

    def _program(
        self, c: Any, tls_id: str, durations: tuple[float, ...], states: tuple[SignalState, ...]
    ) -> SignalProgram | None:
        """The program as green, yellow, red and the time green begins (None unless it is one such cycle)."""
        n = len(durations)
        starts = [k for k in range(n) if states[k] == "G" and states[k - 1] != "G"]
        runs = sum(1 for k in range(n) if states[k] != states[k - 1])
        if len(starts) != 1 or runs > 3:
            return None
        cycle = math.fsum(durations)
        green = math.fsum(d for d, s in zip(durations, states, strict=True) if s == "G")
        yellow = math.fsum(d for d, s in zip(durations, states, strict=True) if s == "Y")
        g0 = starts[0]
        tls = c.trafficlight
        phase = int(tls.getPhase(tls_id))
        elapsed = durations[phase] - (float(tls.getNextSwitch(tls_id)) - self._t_s)
        k, since = g0, 0.0
        while k != phase:
            since += durations[k]
            k = (k + 1) % n
        offset = (self._t_s - since - elapsed) % cycle
        return SignalProgram(cycle_s=cycle, green_s=green, yellow_s=yellow, offset_s=round(offset, 6) % cycle)


def junction_clear(c: Any, waiting_s: float) -> bool:
    """On the approach to an all-way stop: whether SUMO's right of way gives the ego its turn.

    While the ego waits (SUMO counts its waiting time ``waiting_s``), the link's ``isOpen`` is SUMO's own decision
    (it includes the all-way stop's first-come-first-served order); before that, the junction is clear when no
    foe vehicle approaches it.
    """
    links = c.vehicle.getNextLinks(EGO_ID)
    if not links:
        return True
    _lane, _prio, is_open, has_foe, *_rest = links[0]
    if waiting_s > 0.0:
        return bool(is_open)
    return not bool(has_foe)
