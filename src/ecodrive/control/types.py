"""The values that flow between the runner and the controller: :class:`Observation` in, :class:`Command` out.

Distances are measured along the route from the ego's front bumper; gaps are bumper to bumper. Times are absolute
simulation times [s] unless the name says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

SignalState = Literal["G", "Y", "R"]


@dataclass(frozen=True)
class SignalProgram:
    """A fixed-time program as broadcast in a SPaT/MAP message: green from ``offset_s`` (mod cycle), yellow, red."""

    cycle_s: float
    green_s: float
    yellow_s: float
    offset_s: float

    def state_at(self, t_s: float) -> tuple[SignalState, float]:
        """The program's state at ``t_s`` and the absolute time that state ends [s]."""
        tau = (t_s - self.offset_s) % self.cycle_s
        cycle_start = t_s - tau
        if tau < self.green_s:
            return "G", cycle_start + self.green_s
        if tau < self.green_s + self.yellow_s:
            return "Y", cycle_start + self.green_s + self.yellow_s
        return "R", cycle_start + self.cycle_s


@dataclass(frozen=True)
class SpatMessage:
    """Signal phase and timing for the ego's approach, modelled on SAE J2735 SPaT (MovementState)."""

    signal_id: str
    distance_m: float
    """Distance from the ego's front to the stop line [m]."""
    state: SignalState
    """Current state of the ego's movement."""
    min_end_time_s: float
    """Earliest time the current state can end [s]."""
    likely_end_time_s: float
    """Most likely time the current state ends [s]."""
    program: SignalProgram | None = None
    """The fixed-time program, where the signal broadcasts it."""
    timestamp_s: float = 0.0
    """When the message was generated [s]."""


@dataclass(frozen=True)
class LeadVehicle:
    """The vehicle ahead in the ego's lane, as sensed (gap, speed) and, if equipped, as sent over V2V (acceleration)."""

    id: str
    gap_m: float
    """Bumper-to-bumper gap [m]."""
    speed_mps: float
    """Speed [m/s]."""
    accel_mps2: float | None = None
    """Acceleration received over V2V [m/s^2]; ``None`` when the lead has no V2V or the message was lost."""
    v2v_age_s: float = 0.0
    """Age of the V2V message the acceleration comes from [s]."""


@dataclass(frozen=True)
class Neighbour:
    """A vehicle in an adjacent lane (for gap acceptance)."""

    id: str
    gap_m: float
    """Bumper-to-bumper gap [m]: for a leader from the ego's front to its rear, for a follower from its front to the
    ego's rear."""
    speed_mps: float
    """Speed [m/s]."""


@dataclass(frozen=True)
class StopSignAhead:
    """A STOP sign from the map (electronic horizon)."""

    id: str
    distance_m: float
    """Distance from the ego's front to the stop line [m]."""


@dataclass(frozen=True)
class SignalAhead:
    """The next signalised stop line from the map (electronic horizon): known with or without SPaT."""

    id: str
    distance_m: float
    """Distance from the ego's front to the stop line [m]."""


@dataclass(frozen=True)
class PerceivedSignal:
    """The state of the next signal's light as the ego's camera sees it (only within the camera's range)."""

    signal_id: str
    state: SignalState
    """The light's state as seen now."""
    distance_m: float
    """Distance from the ego's front to the stop line [m]."""


@dataclass(frozen=True)
class Observation:
    """Everything the controller may know at one control step."""

    t_s: float
    """Simulation time [s]."""
    s_m: float
    """Ego position along the route (front bumper) [m]."""
    speed_mps: float
    """Ego speed [m/s]."""
    accel_mps2: float
    """Ego acceleration over the last period [m/s^2]."""
    lane_index: int
    """Current lane (0 = rightmost)."""
    n_lanes: int
    """Lanes in the ego's direction."""
    speed_limit_mps: float
    """Speed limit at the ego's position [m/s]."""
    grade_rad: float = 0.0
    """Road grade at the ego [rad]."""
    next_speed_limit_mps: float | None = None
    """The next different speed limit ahead, from the map [m/s]; ``None`` if the limit does not change."""
    next_speed_limit_distance_m: float = math.inf
    """Distance to where that limit begins [m]."""
    route_length_m: float = 0.0
    """Length of the route [m] (the ego stops at its end)."""
    lead: LeadVehicle | None = None
    """The vehicle ahead within sensor range, if any."""
    spat: tuple[SpatMessage, ...] = ()
    """SPaT of the signals ahead within communication range, nearest first."""
    next_stop_sign: StopSignAhead | None = None
    """The next STOP sign ahead, from the map."""
    junction_clear: bool = True
    """At an all-way stop: whether the junction gives the ego its turn (always true without traffic)."""
    left_leader: Neighbour | None = None
    left_follower: Neighbour | None = None
    right_leader: Neighbour | None = None
    right_follower: Neighbour | None = None
    lane_change_allowed_left: bool = False
    """Whether a lane exists to the left (the backend's geometry, not a safety judgement)."""
    lane_change_allowed_right: bool = False
    """Whether a lane exists to the right."""
    next_signal: SignalAhead | None = None
    """The next signal's stop line from the map; ``None`` when there is none ahead or no map is given."""
    perceived_signal: PerceivedSignal | None = None
    """The next signal's light as the camera sees it; ``None`` beyond the camera's range (or without one)."""


@dataclass(frozen=True)
class Command:
    """What the controller asks of the vehicle for the next control period."""

    accel_mps2: float
    """Requested acceleration [m/s^2] (the vehicle's limits still apply)."""
    mode: str
    """The mode that produced the command (recorded in the trace)."""
    lane_change: int = 0
    """-1: change right, +1: change left, 0: keep lane."""
    cross_junction: bool = False
    """At an all-way stop after the full stop: hand the crossing to the simulator's right-of-way logic."""
    reason: str = ""
    """Why the mode is active (recorded when the mode changes)."""
    info: dict[str, float] = field(default_factory=dict)
    """Diagnostics for the trace (e.g. the recommended speed)."""
