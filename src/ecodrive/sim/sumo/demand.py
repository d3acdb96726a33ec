"""Background traffic and the ego for SUMO: vehicle types, departures and route files.

Traffic is a function of the scenario's ``[traffic]`` table, the seed and the horizon only, never of the ego,
so every case run with the same seed sees the same vehicles (ids, types, speed factors) scheduled at the same
times (the paper's section 4 requirement):

- Arterial: ``arterial_veh_per_hour`` in each direction, entering at the route's ends and driving its whole
  length, split evenly over the lanes; cross streets: ``cross_veh_per_hour`` per approach (north and south of
  every signal and STOP sign), going straight across. Departures in one lane are a Poisson process with a
  minimum headway (:attr:`DemandOptions.min_headway_s`: a shifted exponential headway), drawn from a random
  stream per lane keyed by the seed and the stream's name (adding cross traffic does not move the arterial's
  departures).
- Each vehicle draws, from its own stream (seed and id), whether it is erratic (``erratic_share``), whether it
  has V2V (``v2v_share``) and its speed factor. Its vType id encodes both (:data:`TRAFFIC_VTYPES`), which is
  how the backend knows the V2V equipment of a vehicle it meets.
- Normal drivers are SUMO's default car (Krauss car following with driver imperfection sigma 0.5, LC2013 lane
  changing). Erratic drivers: Krauss with sigma 0.9 (strong random speed losses every step: high-frequency
  accelerations), a sharper engine and brakes (accel 3.5, decel 6.0 m/s^2), a wider spread of speed factors
  and random speed perturbations: every few seconds (exponential intervals) their speed factor is redrawn,
  which the backend applies with ``vehicle.setSpeedFactor`` at times that depend on the seed and the vehicle
  only (:func:`speed_perturbations`).
- Background vehicles are inserted at the highest safe speed (``departSpeed="max"``) in their drawn lane. No
  eastbound vehicle is scheduled in the ego's lane shortly before or after the ego's departure
  (:attr:`DemandOptions.ego_clear_window_s`), so the ego's start never delays a background insertion (and is
  never delayed by one).
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ecodrive.errors import SimulationError
from ecodrive.scenario import Scenario, TrafficSpec
from ecodrive.sim.backend import EGO_ID
from ecodrive.sim.sumo.netgen import SumoNetwork
from ecodrive.vehicle.params import VehicleParams

EGO_VTYPE = "ego"
"""vType id of the ego."""
EGO_ROUTE = "r.ego"
"""Route id of the ego."""
EGO_EMISSION_CLASS = "HBEFA4/PC_petrol_Euro-6ab"
"""SUMO emission class of the ego: a Euro 6 gasoline passenger car (HBEFA 4.2), the class of a midsize sedan.
"""

SUMO_CAR_FOLLOW_MODELS = (
    "Krauss", "KraussOrig1", "KraussPS", "KraussX", "EIDM", "IDM", "IDMM", "ACC", "CACC", "W99", "Wiedemann",
    "SmartSK", "Daniel1", "PWagner2009", "BKerner", "CC",
)  # fmt: skip
"""Car-following models SUMO 1.28 accepts as a vType's ``carFollowModel``."""


@dataclass(frozen=True)
class TrafficVType:
    """A background vehicle type: whether its drivers are erratic and whether it is equipped with V2V."""

    id: str
    """SUMO vType id (a key of :data:`TRAFFIC_VTYPES`)."""
    erratic: bool
    """Erratic driver (see the module docstring)."""
    v2v: bool
    """Equipped with V2V: broadcasts its acceleration to the ego."""


TRAFFIC_VTYPES: dict[str, TrafficVType] = {
    t.id: t
    for t in (
        TrafficVType("car", erratic=False, v2v=False),
        TrafficVType("car_v2v", erratic=False, v2v=True),
        TrafficVType("erratic", erratic=True, v2v=False),
        TrafficVType("erratic_v2v", erratic=True, v2v=True),
    )
}
"""The background vehicle types by vType id."""


def traffic_vtype(erratic: bool, v2v: bool) -> TrafficVType:
    """The vType for a combination of driver and equipment."""
    return TRAFFIC_VTYPES[("erratic" if erratic else "car") + ("_v2v" if v2v else "")]


@dataclass(frozen=True)
class DemandOptions:
    """Choices behind the background traffic (the scenario gives the flows and shares)."""

    normal_sigma: float = 0.5
    """Krauss driver imperfection of normal drivers: SUMO's default 0.5. It is applied at every 0.1 s step, so a
    normal car's acceleration jumps by up to about +-1 m/s^2 from step to step while its speed stays within
    +-0.1 m/s (SUMO's Krauss dawdling; see eclipse-sumo/sumo#10494 on its step-length dependence); 0 turns the
    dawdling off (a diagnostic: what V2V accelerations look like without it) [-]."""
    min_headway_s: float = 1.5
    """Smallest headway between two departures in one lane [s]: below ~1.5 s SUMO would delay insertions."""
    normal_speed_factor_dev: float = 0.1
    """Standard deviation of a normal driver's speed factor (SUMO's default ``speedDev``) [-]."""
    speed_factor_range: tuple[float, float] = (0.8, 1.2)
    """Clip of a normal driver's speed factor (SUMO clips its default distribution at +-2 dev) [-]."""
    erratic_sigma: float = 0.9
    """Krauss driver imperfection of erratic drivers (SUMO's default 0.5; 1 is the maximum) [-]."""
    erratic_accel_mps2: float = 3.5
    """Acceleration capability of erratic drivers (SUMO's default car: 2.6) [m/s^2]."""
    erratic_decel_mps2: float = 6.0
    """Deceleration erratic drivers use (SUMO's default car: 4.5) [m/s^2]."""
    erratic_speed_factor_dev: float = 0.2
    """Standard deviation of an erratic driver's speed factor [-]."""
    erratic_speed_factor_range: tuple[float, float] = (0.7, 1.3)
    """Range of an erratic driver's speed factor, initial and perturbed [-]."""
    perturbation_interval_s: float = 6.0
    """Mean interval between two speed-factor perturbations of an erratic driver (exponential) [s]."""
    perturbation_span_s: float = 1800.0
    """Perturbations are drawn up to this long after a vehicle's departure [s]."""
    ego_clear_window_s: tuple[float, float] = (3.0, 10.0)
    """No eastbound departure in the ego's lane from this long before to this long after the ego's [s]."""

    def __post_init__(self) -> None:
        for name in ("normal_sigma", "erratic_sigma"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be within [0, 1] (Krauss sigma), got {getattr(self, name)!r}")


@dataclass(frozen=True)
class TrafficVehicle:
    """One scheduled background vehicle."""

    id: str
    """SUMO vehicle id: the stream's name and a counter (``east.12``, ``tl3.nb.4``)."""
    depart_s: float
    """Scheduled departure [s]."""
    route_id: str
    """Route id (a key of :attr:`TrafficDemand.routes`)."""
    vtype_id: str
    """vType id (a key of :data:`TRAFFIC_VTYPES`)."""
    depart_lane: int
    """Lane it enters on (0 = rightmost)."""
    speed_factor: float
    """Multiplier of the speed limit the driver wants [-]."""


@dataclass(frozen=True)
class TrafficDemand:
    """The background traffic of one scenario, seed and horizon."""

    vehicles: tuple[TrafficVehicle, ...]
    """In order of scheduled departure."""
    routes: dict[str, tuple[str, ...]]
    """Route id -> edge ids."""
    seed: int
    """Seed the traffic was drawn with."""
    options: DemandOptions
    """Choices it was generated with."""


def _stream(seed: int, name: str) -> np.random.Generator:
    """A random stream keyed by the seed and a name (hashlib, so identical in every process)."""
    key = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")
    return np.random.default_rng([seed, key])


def _departures(
    rng: np.random.Generator, rate_veh_s: float, horizon_s: float, min_headway_s: float
) -> list[float]:
    """Departure times of one lane: shifted-exponential headways with the given mean rate."""
    if rate_veh_s <= 0:
        return []
    mean = 1.0 / rate_veh_s
    h_min = min(min_headway_s, 0.8 * mean)  # a flow above 1 / min_headway_s per lane gets shorter headways
    times = []
    t = float(rng.uniform(0.0, mean))
    while t < horizon_s:
        times.append(round(t, 1))
        t += h_min + float(rng.exponential(mean - h_min))
    return times


def generate_traffic(
    traffic: TrafficSpec,
    network: SumoNetwork,
    seed: int,
    horizon_s: float,
    ego_depart_s: float | None = None,
    ego_lane: int = 0,
    options: DemandOptions | None = None,
) -> TrafficDemand:
    """Schedule the background traffic up to ``horizon_s``; deterministic in (traffic, network, seed,
    horizon)."""
    options = options if options is not None else DemandOptions()
    n_lanes = network.lanes_per_direction
    routes: dict[str, tuple[str, ...]] = {
        "r.east": network.eastbound_edges,
        "r.west": network.westbound_edges,
    }
    streams: list[tuple[str, str, int, float]] = []  # (id prefix, route, lane, rate)
    lane_rate = traffic.arterial_veh_per_hour / 3600.0 / n_lanes
    for lane in range(n_lanes):
        streams.append(("east", "r.east", lane, lane_rate))
        streams.append(("west", "r.west", lane, lane_rate))
    for item in network.intersections:
        routes[f"r.{item.id}.nb"] = (item.south_in, item.north_out)
        routes[f"r.{item.id}.sb"] = (item.north_in, item.south_out)
        streams.append((f"{item.id}.nb", f"r.{item.id}.nb", 0, traffic.cross_veh_per_hour / 3600.0))
        streams.append((f"{item.id}.sb", f"r.{item.id}.sb", 0, traffic.cross_veh_per_hour / 3600.0))
    scheduled: dict[str, list[tuple[float, int]]] = {}
    for prefix, _route, lane, rate in streams:
        times = _departures(_stream(seed, f"{prefix}/lane{lane}"), rate, horizon_s, options.min_headway_s)
        if prefix == "east" and lane == ego_lane and ego_depart_s is not None:
            before, after = options.ego_clear_window_s
            times = [t for t in times if not ego_depart_s - before <= t <= ego_depart_s + after]
        scheduled.setdefault(prefix, []).extend((t, lane) for t in times)
    vehicles: list[TrafficVehicle] = []
    route_of = {prefix: route for prefix, route, _lane, _rate in streams}
    for prefix, items in scheduled.items():
        items.sort()
        for k, (t, lane) in enumerate(items):
            vid = f"{prefix}.{k}"
            rng = _stream(seed, f"vehicle/{vid}")
            erratic = bool(rng.random() < traffic.erratic_share)
            v2v = bool(rng.random() < traffic.v2v_share)
            if erratic:
                lo, hi = options.erratic_speed_factor_range
                factor = float(np.clip(rng.normal(1.0, options.erratic_speed_factor_dev), lo, hi))
            else:
                lo, hi = options.speed_factor_range
                factor = float(np.clip(rng.normal(1.0, options.normal_speed_factor_dev), lo, hi))
            vtype = traffic_vtype(erratic, v2v).id
            vehicles.append(TrafficVehicle(vid, t, route_of[prefix], vtype, lane, round(factor, 4)))
    vehicles.sort(key=lambda v: (v.depart_s, v.id))
    return TrafficDemand(tuple(vehicles), routes, seed, options)


def speed_perturbations(
    seed: int, vehicle_id: str, depart_s: float, options: DemandOptions
) -> Iterator[tuple[float, float]]:
    """(time [s], new speed factor) of an erratic vehicle's perturbations, in time order (its own random
    stream)."""
    rng = _stream(seed, f"perturb/{vehicle_id}")
    lo, hi = options.erratic_speed_factor_range
    t = depart_s
    while t < depart_s + options.perturbation_span_s:
        t += max(0.1, float(rng.exponential(options.perturbation_interval_s)))
        yield round(t, 1), round(float(rng.uniform(lo, hi)), 4)


def _vtype_elements(parent: ET.Element, options: DemandOptions) -> None:
    colors = {"car": "1,1,0", "car_v2v": "0,0.6,1", "erratic": "1,0.3,0", "erratic_v2v": "1,0,0.8"}
    for vt in TRAFFIC_VTYPES.values():
        attrs = {"id": vt.id, "color": colors[vt.id], "sigma": f"{options.normal_sigma:g}"}
        if vt.erratic:
            attrs |= {
                "sigma": f"{options.erratic_sigma:g}",
                "accel": f"{options.erratic_accel_mps2:g}",
                "decel": f"{options.erratic_decel_mps2:g}",
            }
        ET.SubElement(parent, "vType", attrs)


def write_traffic(demand: TrafficDemand, path: Path) -> None:
    """Write the background traffic as a SUMO route file (vehicles sorted by departure)."""
    root = ET.Element("routes")
    _vtype_elements(root, demand.options)
    for rid, edges in demand.routes.items():
        ET.SubElement(root, "route", {"id": rid, "edges": " ".join(edges)})
    for v in demand.vehicles:
        ET.SubElement(
            root,
            "vehicle",
            {
                "id": v.id,
                "type": v.vtype_id,
                "route": v.route_id,
                "depart": f"{v.depart_s:.1f}",
                "departLane": str(v.depart_lane),
                "departPos": "base",
                "departSpeed": "max",
                "speedFactor": f"{v.speed_factor:.4f}",
            },
        )
    _write_atomic(root, path)


@dataclass(frozen=True)
class EgoSetup:
    """How the ego is defined in SUMO."""

    vehicle: VehicleParams
    """The ego's vehicle (length, mass, braking capability)."""
    depart_s: float
    """Departure [s]."""
    lane_index: int
    """Lane it enters on (0 = rightmost)."""
    sumo_driven: bool
    """SUMO's driver model drives the ego (otherwise ecodrive imposes its speed)."""
    car_follow_model: str | None = None
    """SUMO car-following model of a SUMO-driven ego; ``None`` = SUMO's default (Krauss)."""
    accel_mps2: float = 1.5
    """Acceleration SUMO's driver uses for the ego (the scenario's comfort limit, so SUMO's peer drives alike)
    [m/s^2]."""
    decel_mps2: float = 2.0
    """Deceleration SUMO's driver plans with for the ego (the scenario's comfort limit) [m/s^2]."""


def ego_setup(
    scenario: Scenario, vehicle: VehicleParams, sumo_driven: bool, car_follow_model: str | None
) -> EgoSetup:
    """The ego's SUMO definition from the scenario; raises ``SimulationError`` for an unknown car-following
    model."""
    if car_follow_model is not None and car_follow_model not in SUMO_CAR_FOLLOW_MODELS:
        raise SimulationError(
            f"unknown SUMO car-following model {car_follow_model!r} "
            f"(known: {', '.join(SUMO_CAR_FOLLOW_MODELS)})"
        )
    return EgoSetup(
        vehicle=vehicle,
        depart_s=scenario.ego.depart_s,
        lane_index=scenario.ego.lane_index,
        sumo_driven=sumo_driven,
        car_follow_model=car_follow_model,
        accel_mps2=scenario.controller.comfort_accel_mps2,
        decel_mps2=scenario.controller.comfort_decel_mps2,
    )


def write_ego(ego: EgoSetup, network: SumoNetwork, path: Path) -> None:
    """Write the ego's vType, route and vehicle as a SUMO route file."""
    if ego.lane_index >= network.lanes_per_direction:
        raise SimulationError(
            f"ego.lane_index = {ego.lane_index} but the arterial has {network.lanes_per_direction} lane(s)"
        )
    root = ET.Element("routes")
    attrs = {
        "id": EGO_VTYPE,
        "length": f"{ego.vehicle.length_m:g}",
        "mass": f"{ego.vehicle.mass_kg:g}",
        "speedDev": "0",
        "sigma": "0",
        "emissionClass": EGO_EMISSION_CLASS,
        "accel": f"{ego.accel_mps2:g}",
        "decel": f"{ego.decel_mps2:g}",
        "emergencyDecel": f"{ego.vehicle.max_brake_decel_mps2:g}",
        "color": "1,0.4,0.8",
    }
    if ego.sumo_driven and ego.car_follow_model is not None:
        attrs["carFollowModel"] = ego.car_follow_model
    ET.SubElement(root, "vType", attrs)
    ET.SubElement(root, "route", {"id": EGO_ROUTE, "edges": " ".join(network.eastbound_edges)})
    ET.SubElement(
        root,
        "vehicle",
        {
            "id": EGO_ID,
            "type": EGO_VTYPE,
            "route": EGO_ROUTE,
            "depart": f"{ego.depart_s:.1f}",
            "departLane": str(ego.lane_index),
            "departPos": "base",
            "departSpeed": "0",
            "speedFactor": "1",
        },
    )
    _write_atomic(root, path)


def _write_atomic(root: ET.Element, path: Path) -> None:
    """Write an XML file through a private temporary file and a rename (concurrent runs may write the same
    file)."""
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode") + "\n"
    try:
        with tempfile.NamedTemporaryFile("w", encoding="utf-8", dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".tmp", delete=False) as fh:  # fmt: skip
            fh.write(text)
        os.replace(fh.name, path)
    except OSError as exc:
        raise SimulationError(f"cannot write {path}: {exc}") from None


def round_up_horizon_s(horizon_s: float) -> float:
    """Horizons are rounded up to whole minutes so that nearby horizons share one cached traffic file [s]."""
    return 60.0 * math.ceil(horizon_s / 60.0)
