"""The protocol every simulation backend implements, and the values it exchanges with the runner.

A backend knows the road, the traffic and the signals; it knows nothing of the controller's modes. Each simulation
step the runner calls :meth:`Backend.read` (the ground truth around the ego), decides, then :meth:`Backend.apply`
and :meth:`Backend.advance`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

from ecodrive.cases import GlosaOptions
from ecodrive.control.types import SignalProgram, SignalState
from ecodrive.defaults import SENSOR_RANGE_M
from ecodrive.route import Route
from ecodrive.scenario import SIMULATION_STEP_S, Scenario
from ecodrive.vehicle.params import VehicleParams

EGO_ID = "ego"
"""The ego vehicle's id in every backend."""


@dataclass(frozen=True)
class RunSpec:
    """Everything a backend needs to set up one run."""

    scenario: Scenario
    route: Route
    vehicle: VehicleParams
    seed: int
    with_traffic: bool
    ego_driver: Literal["ecodrive", "sumo"] = "ecodrive"
    """Who drives the ego: ecodrive's controller (speed imposed, SUMO's checks off) or SUMO's own driver model."""
    ego_car_follow_model: str | None = None
    """For a SUMO-driven ego: SUMO's car-following model (e.g. ``"CACC"``); ``None`` = SUMO's default (Krauss)."""
    glosa: GlosaOptions | None = None
    """For a SUMO-driven ego: equip it with SUMO's GLOSA device."""
    step_length_s: float = SIMULATION_STEP_S
    """Simulation step [s]."""
    sensor_range_m: float = SENSOR_RANGE_M
    """Range of the ego's perception of the vehicles around it [m]."""
    read_neighbours: bool = True
    """Whether the backend reports the vehicles in the adjacent lanes (``EgoView.left_leader`` and the
    others; ``None`` when off). Only lane changes use them, and they cost a traffic simulator several queries
    a step: the runner turns them off for a controller without the Lane Change mode."""
    max_time_s: float = 3600.0
    """Simulation time after which the run is abandoned [s]."""
    gui: bool = False
    """Open a GUI (SUMO only)."""
    work_dir: Path | None = None
    """Folder for generated files (SUMO only; a cache folder when ``None``)."""


@dataclass(frozen=True)
class SignalView:
    """Ground truth about one signal ahead of the ego."""

    signal_id: str
    distance_m: float
    """Ego front to stop line [m]."""
    state: SignalState
    next_switch_s: float
    """Absolute time at which the current state ends [s]."""
    program: SignalProgram | None = None


@dataclass(frozen=True)
class OtherVehicle:
    """Another vehicle near the ego (ground truth)."""

    id: str
    gap_m: float
    """Bumper-to-bumper gap [m] (see :class:`~ecodrive.control.types.Neighbour`)."""
    speed_mps: float
    accel_mps2: float
    v2v: bool
    """Whether the vehicle is equipped with V2V."""


@dataclass(frozen=True)
class EgoView:
    """One step's reading of the ego and what is around it."""

    t_s: float
    """Simulation time [s]."""
    entered: bool
    """The ego is in the network."""
    arrived: bool
    """The ego has reached the end of the route and left."""
    s_m: float = 0.0
    """Position along the route (front bumper) [m]."""
    speed_mps: float = 0.0
    accel_mps2: float = 0.0
    lane_index: int = 0
    lead: OtherVehicle | None = None
    left_leader: OtherVehicle | None = None
    left_follower: OtherVehicle | None = None
    right_leader: OtherVehicle | None = None
    right_follower: OtherVehicle | None = None
    signals: tuple[SignalView, ...] = ()
    """Signals ahead, nearest first."""
    junction_clear: bool = True
    """At an all-way stop, whether the junction's right-of-way lets the ego go now."""
    fuel_rate_hbefa_g_s: float | None = None
    """Fuel rate by SUMO's HBEFA4 model over the last step [g/s]; ``None`` without SUMO."""
    collisions: tuple[tuple[str, str, str], ...] = ()
    """Collisions involving the ego reported this step: (collider, victim, kind)."""
    lane_changing: bool = False
    extra: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class EgoControl:
    """What the runner imposes on the ego for the next step."""

    speed_mps: float
    """Speed at the end of the next step [m/s] (already within the vehicle's limits)."""
    accel_mps2: float
    """Acceleration over the next step [m/s^2]."""
    lane_change: int = 0
    """-1 right, +1 left, 0 keep."""
    cross_junction: bool = False
    """Let the simulator's right-of-way logic decide when the ego crosses the all-way stop it waits at."""


class Backend(Protocol):
    """A traffic simulator seen from the runner."""

    name: str
    """``"sumo"`` or ``"kinematic"``."""

    def start(self, spec: RunSpec) -> None:
        """Build (or load from cache) and start the simulation. Raises ``SimulationError``."""
        ...

    def read(self) -> EgoView:
        """The ego and its surroundings now."""
        ...

    def apply(self, control: EgoControl | None) -> None:
        """Impose the ego's next speed (and lane change); ``None`` when the simulator drives the ego itself."""
        ...

    def advance(self) -> None:
        """Advance one simulation step. Raises ``SimulationError`` if the simulator fails."""
        ...

    def departures(self) -> list[tuple[str, float]]:
        """(vehicle id, departure time) of every background vehicle that entered so far, in order."""
        ...

    def close(self) -> None:
        """Stop the simulation and release its resources (idempotent)."""
        ...
