"""V2X: vehicle-to-vehicle messages over a channel with latency and loss, and SPaT messages from signal views.

The V2V channel stands for a DSRC / C-V2X link carrying SAE J2735 Basic Safety Messages (BSM) at 10 Hz: each
vehicle broadcasts its speed and acceleration, a receiver gets the newest message whose latency has elapsed,
and a message older than a timeout counts as lost. Loss is a Bernoulli draw per message from a seeded
:class:`numpy.random.Generator`, so runs are reproducible.

SPaT (signal phase and timing) for the ego is built from the backend's ground truth by
:func:`spat_from_views`, with optional faults (message loss, staleness, wrong states, a broadcaster whose
timing is off) through :class:`SpatFaults`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ecodrive.control.types import LeadVehicle, SignalProgram, SignalState, SpatMessage
from ecodrive.sim.backend import OtherVehicle, SignalView

_TIME_EPS_S = 1e-9
"""Tolerance on time comparisons, so that a 0.1 s latency at a 0.1 s step is not lost to rounding [s]."""


@dataclass(frozen=True)
class V2VMessage:
    """One broadcast of a vehicle's state (the motion part of a J2735 BSM)."""

    sender_id: str
    """Id of the sending vehicle."""
    t_s: float
    """Time the message was generated [s]."""
    speed_mps: float
    """Sender's speed [m/s]."""
    accel_mps2: float
    """Sender's longitudinal acceleration [m/s^2]."""


@dataclass(frozen=True)
class V2VChannelParams:
    """Link quality of the V2V channel."""

    latency_s: float = 0.1
    """End-to-end delay from generation to delivery: one BSM period at 10 Hz. A message is generated, queued
    and sent within one period, so 0.1 s bounds the delay of a working link from above [s]."""
    loss_probability: float = 0.0
    """Probability that one message is lost (independent draws) [-]."""
    timeout_s: float = 0.5
    """A message older than this counts as lost: five missed BSMs at 10 Hz, the usual CACC link-loss criterion
    [s]."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0):
            raise ValueError(f"latency_s must be a finite number >= 0, got {self.latency_s!r}")
        if not (0.0 <= self.loss_probability <= 1.0):
            raise ValueError(f"loss_probability must be in [0, 1], got {self.loss_probability!r}")
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise ValueError(f"timeout_s must be a finite number > 0, got {self.timeout_s!r}")


class V2VChannel:
    """A broadcast channel: :meth:`send` every message, :meth:`receive` the newest delivered one from a
    sender.

    Messages from one sender are delivered in order (a constant latency). The channel keeps, per sender, the
    messages in flight and the newest delivered one; a delivered message whose age exceeds ``timeout_s`` is no
    longer returned.
    """

    def __init__(self, params: V2VChannelParams | None = None, seed: int | np.random.Generator = 0) -> None:
        self.params = params if params is not None else V2VChannelParams()
        self._seed = seed
        self._rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self._in_flight: dict[str, deque[V2VMessage]] = {}
        self._delivered: dict[str, V2VMessage] = {}
        self.sent_count = 0
        """Messages handed to :meth:`send`."""
        self.lost_count = 0
        """Messages dropped by the loss draw."""

    def reset(self) -> None:
        """Forget every message (and restart the loss draws if the channel was built from an integer seed)."""
        if not isinstance(self._seed, np.random.Generator):
            self._rng = np.random.default_rng(self._seed)
        self._in_flight.clear()
        self._delivered.clear()
        self.sent_count = 0
        self.lost_count = 0

    def send(self, message: V2VMessage) -> bool:
        """Broadcast a message; returns whether it survived the loss draw (it still arrives only after the
        latency)."""
        self.sent_count += 1
        p = self.params.loss_probability
        if p > 0.0 and (p >= 1.0 or self._rng.random() < p):
            self.lost_count += 1
            return False
        self._in_flight.setdefault(message.sender_id, deque()).append(message)
        return True

    def receive(self, sender_id: str, t_s: float) -> V2VMessage | None:
        """The newest message from ``sender_id`` delivered by ``t_s``, or ``None`` if there is none younger
        than the timeout."""
        queue = self._in_flight.get(sender_id)
        if queue:
            while queue and queue[0].t_s + self.params.latency_s <= t_s + _TIME_EPS_S:
                self._delivered[sender_id] = queue.popleft()
        msg = self._delivered.get(sender_id)
        if msg is None or t_s - msg.t_s > self.params.timeout_s + _TIME_EPS_S:
            return None
        return msg


def lead_from_view(lead: OtherVehicle, message: V2VMessage | None, t_s: float) -> LeadVehicle:
    """The controller's view of the lead: gap and speed from the ego's sensors, acceleration from V2V.

    The acceleration is ``None`` when the lead has no V2V, when no fresh message was received, or when the
    message is from another vehicle (the lead changed).
    """
    if not lead.v2v or message is None or message.sender_id != lead.id:
        return LeadVehicle(lead.id, lead.gap_m, lead.speed_mps, None, 0.0)
    return LeadVehicle(lead.id, lead.gap_m, lead.speed_mps, message.accel_mps2, max(0.0, t_s - message.t_s))


@dataclass(frozen=True)
class SpatFaults:
    """Faults injected into SPaT reception (default: none).

    Three kinds: messages that do not arrive (``loss_probability``), messages that arrive old
    (``staleness_s``), and messages that disagree with the real signal: a wrong state now and then
    (``wrong_state_probability``) or a broadcaster whose timing is off by ``time_shift_s`` (a lying offset:
    every message, state, end times and program alike, describes the signal as it will be ``time_shift_s``
    later; the messages are fresh and consistent with one another, so only the real light shows the lie).
    """

    loss_probability: float = 0.0
    """Probability that one signal's message is missing at one step (independent draws) [-]."""
    staleness_s: float = 0.0
    """Age of the messages received: they describe the signal as it was this long ago [s]."""
    wrong_state_probability: float = 0.0
    """Probability that one message reports a wrong state (one of the two other states, equally likely;
    the timing fields stay as they are) [-]."""
    time_shift_s: float = 0.0
    """Error of the broadcaster's timing: the messages describe the signal as it will be this much later
    (negative: earlier) [s]."""

    def __post_init__(self) -> None:
        for name in ("loss_probability", "wrong_state_probability"):
            value = getattr(self, name)
            if not (0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        if not (math.isfinite(self.staleness_s) and self.staleness_s >= 0):
            raise ValueError(f"staleness_s must be a finite number >= 0, got {self.staleness_s!r}")
        if not math.isfinite(self.time_shift_s):
            raise ValueError(f"time_shift_s must be a finite number, got {self.time_shift_s!r}")


_OTHER_STATES: dict[SignalState, tuple[SignalState, SignalState]] = {
    "G": ("Y", "R"),
    "Y": ("G", "R"),
    "R": ("G", "Y"),
}
"""The wrong states a faulty message may report instead of each state."""


def program_state(program: SignalProgram, t_s: float) -> tuple[SignalState, float]:
    """State of a fixed-time program at ``t_s`` and the absolute time that state ends [s]."""
    return program.state_at(t_s)


def shifted_program(program: SignalProgram, time_shift_s: float) -> SignalProgram:
    """The program as a broadcaster whose timing runs ``time_shift_s`` ahead describes it."""
    offset = (program.offset_s - time_shift_s) % program.cycle_s
    return replace(program, offset_s=offset)


def spat_from_views(
    views: Sequence[SignalView],
    t_s: float,
    range_m: float,
    *,
    faults: SpatFaults | None = None,
    rng: np.random.Generator | None = None,
) -> tuple[SpatMessage, ...]:
    """SPaT messages of the signals ahead within ``range_m``, nearest first.

    For a fixed-time signal the earliest and the likely end of the current state are both its next switch.
    With ``faults`` (see :class:`SpatFaults`), each message is dropped with ``faults.loss_probability``
    (drawn from ``rng``, required for any random fault), describes the signal as it was ``faults.staleness_s``
    ago and as a broadcaster ``faults.time_shift_s`` ahead would (state and end time from the broadcast
    program; without a program only the timestamp ages and the end time shifts), and reports a wrong state
    with ``faults.wrong_state_probability``.
    """
    f = faults if faults is not None else SpatFaults()
    loss, wrong = f.loss_probability, f.wrong_state_probability
    staleness_s, shift_s = f.staleness_s, f.time_shift_s
    if (loss > 0.0 or wrong > 0.0) and rng is None:
        raise ValueError(
            "spat_from_views: a seeded numpy Generator (rng) is required when loss_probability or "
            "wrong_state_probability > 0"
        )
    ahead = sorted((v for v in views if 0.0 <= v.distance_m <= range_m), key=lambda v: v.distance_m)
    out: list[SpatMessage] = []
    for view in ahead:
        if loss > 0.0 and rng is not None and (loss >= 1.0 or rng.random() < loss):
            continue
        state, end_s, program = view.state, view.next_switch_s, view.program
        stamp_s = t_s - staleness_s
        if program is not None and shift_s != 0.0:
            program = shifted_program(program, shift_s)
        if program is not None and (staleness_s > 0.0 or shift_s != 0.0):
            state, end_s = program_state(program, stamp_s)
        elif shift_s != 0.0:
            end_s -= shift_s
        if wrong > 0.0 and rng is not None and (wrong >= 1.0 or rng.random() < wrong):
            state = _OTHER_STATES[state][int(rng.random() < 0.5)]
        out.append(
            SpatMessage(
                signal_id=view.signal_id,
                distance_m=view.distance_m,
                state=state,
                min_end_time_s=end_s,
                likely_end_time_s=end_s,
                program=program,
                timestamp_s=stamp_s,
            )
        )
    return tuple(out)
