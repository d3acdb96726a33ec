"""The controller's contract: the values that flow between the runner, the controller and its modes.

:class:`Observation` in, :class:`Command` out; between them every mode implements :class:`Mode`: it sees an
``Observation`` (and a small :class:`ModeContext` from the controller) and returns a :class:`Decision`.
:class:`ControllerParams` holds the parameters the modes and the controller share. This module imports nothing of
ecodrive's but the shared defaults, so every layer above can use it.

Distances are measured along the route from the ego's front bumper; gaps are bumper to bumper. Times are absolute
simulation times [s] unless the name says otherwise.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import ClassVar, Literal, Protocol

from ecodrive.defaults import (
    COMFORT_ACCEL_MPS2,
    COMFORT_DECEL_MPS2,
    DEFAULT_TIME_WEIGHT_G_PER_S,
    JERK_LIMIT_MPS3,
    SENSOR_RANGE_M,
    STOPPED_SPEED_MPS,
)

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


@dataclass(frozen=True, slots=True)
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
    v_ref_mps: float = math.nan
    """The reference speed of the active mode (recorded in the trace) [m/s]."""
    safety_override: bool = False
    """Whether the safety layer overrode the modes' command."""
    spat_untrusted: bool = False
    """Whether the next signal's SPaT was not trusted at this step."""


@dataclass(frozen=True)
class ControllerParams:
    """Parameters shared by the modes and the high-level controller (units in the names)."""

    control_period_s: float = 0.1
    """Period at which the controller runs [s]."""
    comfort_accel_mps2: float = COMFORT_ACCEL_MPS2
    """Comfort acceleration limit for planned manoeuvres [m/s^2]."""
    comfort_decel_mps2: float = COMFORT_DECEL_MPS2
    """Comfort deceleration limit for planned manoeuvres (positive number) [m/s^2]."""
    jerk_limit_mps3: float = JERK_LIMIT_MPS3
    """Comfort jerk limit of planned profiles [m/s^3]."""
    spat_range_m: float = 300.0
    """V2I communication range: SPaT is received from signals closer than this [m]."""
    sensor_range_m: float = SENSOR_RANGE_M
    """Perception range for the lead vehicle [m]."""
    v2v_range_m: float = 300.0
    """V2V communication range [m]."""
    stop_sign_wait_s: float = 5.0
    """Wait at a STOP sign after the full stop (the paper's 5 s) [s]."""
    stop_speed_mps: float = STOPPED_SPEED_MPS
    """Below this speed the ego counts as stopped [m/s]."""
    max_brake_decel_mps2: float = 8.0
    """Emergency braking capability (the vehicle's limit) [m/s^2]."""
    time_weight_g_per_s: float = DEFAULT_TIME_WEIGHT_G_PER_S
    """Time weight of the modes that price time, as the DP's [g/s]."""


class SpeedReference(Protocol):
    """A distance-indexed reference speed, e.g. the Eco-Cruise DP profile."""

    def speed_at(self, s_m: float) -> float:
        """Reference speed at a position [m/s]."""
        ...

    def accel_at(self, s_m: float) -> float:
        """Reference acceleration at a position [m/s^2]."""
        ...


class LeadVerdict(enum.Enum):
    """The leader monitor's judgement of the lead."""

    NORMAL = "normal"
    ERRATIC = "erratic"
    """Its acceleration fluctuates beyond the monitor's threshold."""
    SLOW = "slow"
    """Well below the reference speed for a while (and not erratic)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Decision:
    """One mode's answer at one step."""

    accel_mps2: float
    """Acceleration that carries out the decision over the next period [m/s^2] (0 for a mode that advises no
    acceleration, such as the leader monitor)."""
    speed_mps: float = math.nan
    """The mode's reference speed [m/s]."""
    applies: bool = True
    """Whether the mode applies now (e.g. Pass-at-Green only while a pass in green is feasible)."""
    finished: bool = False
    """Whether the mode has done its job (a departure at its target speed, the wait at a STOP sign over, the ego
    stopped at a red light's line, a lane change ended)."""
    lane_change: int = 0
    """Lane change requested: +1 left, -1 right, 0 none."""
    lead_verdict: LeadVerdict | None = None
    """The leader monitor's verdict (``None`` from the other modes)."""
    label: str = ""
    """The name the trace shows for this decision where it is not the mode's own (the Transition State's
    ``speed-up`` or ``speed-down``)."""
    reason: str = ""
    """Short human-readable reason (logged on mode changes)."""


@dataclass(frozen=True, slots=True)
class ModeContext:
    """What the controller tells a mode besides the observation."""

    horizon_m: float | None = None
    """Eco-Cruise: the preview ends here, e.g. at the next mandatory stop line [m ahead]."""
    reference_speed_mps: float | None = None
    """The Eco-Cruise speed at the ego (the leader monitor's and Lane Change's reference; the Transition
    State's target) [m/s]."""
    lead_verdict: LeadVerdict | None = None
    """Lane Change: the leader monitor's latest verdict."""


NO_CONTEXT = ModeContext()
"""The context of a mode that needs none."""


class Mode(Protocol):
    """A driving mode (or monitor): constructed with its parameters, reset at the start of a run, asked for a
    :class:`Decision` every control step. Modes never import a backend or the runner."""

    name: ClassVar[str]
    """Registry name, also the trace's mode label."""

    def reset(self) -> None:
        """Forget any state (plans, filters, verdicts) from before."""
        ...

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """The mode's decision for this step."""
        ...
