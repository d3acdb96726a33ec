"""The SUMO backend: network and demand generation from a scenario, and :class:`SumoBackend`.

Importing this package does not import SUMO (libsumo, traci, sumolib are imported when a simulation starts),
so the rest of ecodrive and its tests run without SUMO installed.
"""

from ecodrive.sim.sumo.backend import SumoBackend
from ecodrive.sim.sumo.binaries import BIN_DIR_ENV, find_binary
from ecodrive.sim.sumo.demand import (
    TRAFFIC_VTYPES,
    DemandOptions,
    TrafficDemand,
    TrafficVehicle,
    TrafficVType,
    generate_traffic,
)
from ecodrive.sim.sumo.netgen import (
    Intersection,
    NetgenOptions,
    SumoNetwork,
    build_network,
    default_cache_root,
)

__all__ = [
    "BIN_DIR_ENV",
    "TRAFFIC_VTYPES",
    "DemandOptions",
    "Intersection",
    "NetgenOptions",
    "SumoBackend",
    "SumoNetwork",
    "TrafficDemand",
    "TrafficVType",
    "TrafficVehicle",
    "build_network",
    "default_cache_root",
    "find_binary",
    "generate_traffic",
]
