"""A generated SUMO network as the rest of ecodrive sees it: its files, its edges and its junctions, and the
choices (:class:`NetgenOptions`) the scenario does not make. Built by :func:`ecodrive.sim.sumo.netgen.build_network`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from ecodrive.units import MPH_TO_MPS


@dataclass(frozen=True)
class NetgenOptions:
    """Choices the scenario does not make (cross streets, the cross street's share of a signal's red)."""

    cross_street_length_m: float = 300.0
    """Length of each cross-street arm from the arterial: room for a queue at a red light [m]."""
    cross_speed_limit_mps: float = 25.0 * MPH_TO_MPS
    """Speed limit of the cross streets: 25 mph, a residential street in Ohio (ORC 4511.21) [m/s]."""
    cross_yellow_s: float = 3.0
    """Yellow of the cross street: 3 s, the ITE minimum for 25-30 mph approaches [s]."""
    all_red_s: float = 1.5
    """All-red clearance after each yellow (1-2 s typical, ITE) [s]; shortened for a short arterial red."""
    merge_margin_m: float = 5.0
    """A segment boundary closer than this to a junction's edge gets no node of its own [m]."""
    min_end_margin_m: float = 20.0
    """Smallest distance between a junction and either end of the route [m] (room for the ego to enter)."""
    precision_digits: int = 4
    """Decimal digits netconvert writes (its default 2 would round 15.6464 m/s to 15.65 m/s)."""


@dataclass(frozen=True)
class Intersection:
    """A junction of the arterial with a cross street."""

    id: str
    """The scenario's signal or STOP sign id (also the SUMO node id and, for a signal, the TLS id)."""
    kind: Literal["signal", "stop"]
    """A traffic light or an all-way STOP sign."""
    position_m: float
    """Eastbound stop line [m along the route]."""
    center_m: float
    """x of the junction's centre [m]."""
    north_in: str
    """Edge from the north end towards the arterial (southbound traffic)."""
    north_out: str
    """Edge from the arterial to the north end."""
    south_in: str
    """Edge from the south end towards the arterial (northbound traffic)."""
    south_out: str
    """Edge from the arterial to the south end."""
    east_in: str
    """Eastbound arterial edge ending at the junction (its end is the stop line)."""
    east_out: str
    """Eastbound arterial edge leaving the junction."""


@dataclass(frozen=True)
class SumoNetwork:
    """A built network: its files and the ids demand generation and the backend need."""

    folder: Path
    """Folder holding the generated files."""
    net_file: Path
    """The SUMO network (``net.net.xml``)."""
    eastbound_edges: tuple[str, ...]
    """Arterial edges in the ego's direction, in route order."""
    westbound_edges: tuple[str, ...]
    """Arterial edges in the opposite direction, in driving order."""
    intersections: tuple[Intersection, ...]
    """Signals and STOP signs in route order."""
    length_m: float
    """Route length (x of the arterial's east end) [m]."""
    lanes_per_direction: int
    """Arterial lanes per direction."""
    lane_count: int
    """Lanes in the whole network, internal lanes included (SUMO keeps one random stream per lane with enough
    ``--thread-rngs``)."""

    def to_json(self) -> str:
        """The network's description (stored next to its files)."""
        data = dataclasses.asdict(self)
        data["folder"] = "."
        data["net_file"] = self.net_file.name
        return json.dumps(data, indent=1, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, folder: Path) -> SumoNetwork:
        """Read a description written by :meth:`to_json` for the files in ``folder``."""
        data = json.loads(text)
        return cls(
            folder=folder,
            net_file=folder / data["net_file"],
            eastbound_edges=tuple(data["eastbound_edges"]),
            westbound_edges=tuple(data["westbound_edges"]),
            intersections=tuple(Intersection(**item) for item in data["intersections"]),
            length_m=float(data["length_m"]),
            lanes_per_direction=int(data["lanes_per_direction"]),
            lane_count=int(data["lane_count"]),
        )
