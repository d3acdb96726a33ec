"""Scenario -> SUMO plain XML: the arterial's nodes and edges (``net.nod.xml``, ``net.edg.xml``) and the signal
programs (``net.tll.xml``), which ``netconvert`` turns into a network (:mod:`ecodrive.sim.sumo.netconvert`).

Geometry. The arterial runs along the x axis and route position ``s`` [m] is the x coordinate: eastbound (the
ego's direction, lanes at y < 0) and westbound (y > 0), with the scenario's lanes per direction. Nodes sit at
segment boundaries (where speed limits change) and at intersections; every node has the Route's elevation as its
z, every edge a 3-D shape with a point at each segment boundary it spans. A cross street (one lane each way,
:attr:`NetgenOptions.cross_street_length_m` to each side, flat at the junction's elevation) meets the arterial
at every signal and STOP sign. A segment boundary within :attr:`NetgenOptions.merge_margin_m` of a junction gets
no node of its own: its grade change stays exact (a shape point), its speed-limit change moves to the junction
(an edge takes the limit of the segment covering most of it).

Signals. The junction of a signal is a ``traffic_light`` node whose TLS id is the scenario's signal id
(``tl1``). Its static program (:func:`signal_plan`): arterial green ``green_s``, arterial yellow ``yellow_s``,
all-red, cross green, cross yellow, all-red (the arterial's red holds the two all-reds and the cross street's
green and yellow); left turns yield (``g``). It starts with the arterial green and its ``offset`` is
``offset_s``: SUMO's offset is the time at which the program's first phase begins (modulo the cycle), which is
:meth:`ecodrive.route.Signal.state_at`'s convention. STOP signs are ``allway_stop`` junctions.
"""

from __future__ import annotations

import itertools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ecodrive.errors import SimulationError
from ecodrive.route import Route, Signal
from ecodrive.sim.sumo.network import Intersection, NetgenOptions


@dataclass(frozen=True)
class PhasePlan:
    """One signal's program: phases and SUMO's offset."""

    phases: tuple[tuple[float, str, str], ...]
    """(duration [s], arterial state, cross-street state), states ``G``, ``y`` or ``r``."""
    offset_s: float
    """SUMO's ``offset`` attribute [s]."""

    @property
    def cycle_s(self) -> float:
        """Cycle length [s]."""
        return math.fsum(p[0] for p in self.phases)


def signal_plan(signal: Signal, options: NetgenOptions) -> PhasePlan:
    """The program of one signal: arterial green, yellow, all-red, cross green, cross yellow, all-red."""
    red = signal.red_s
    all_red = _round_tenth(min(options.all_red_s, red / 8.0))
    cross_yellow = _round_tenth(min(options.cross_yellow_s, red / 4.0))
    cross_green = red - 2.0 * all_red - cross_yellow
    phases: list[tuple[float, str, str]] = [(signal.green_s, "G", "r")]
    if signal.yellow_s > 0:
        phases.append((signal.yellow_s, "y", "r"))
    if all_red > 0:
        phases.append((all_red, "r", "r"))
    phases.append((cross_green, "r", "G"))
    if cross_yellow > 0:
        phases.append((cross_yellow, "r", "y"))
    if all_red > 0:
        phases.append((all_red, "r", "r"))
    # SUMO's offset is the time the first phase (the arterial green) begins, modulo the cycle (the tests
    # compare
    # SUMO's state with Signal.state_at at every step).
    return PhasePlan(tuple(phases), signal.offset_s % signal.cycle_s)


def _round_tenth(x: float) -> float:
    return math.floor(x * 10.0 + 1e-9) / 10.0


@dataclass(frozen=True)
class _Node:
    id: str
    x_m: float
    kind: Literal["end", "boundary", "signal", "stop"]


def check_spacing(route: Route, options: NetgenOptions) -> None:
    for item in route.intersections():
        if (
            item.position_m < options.min_end_margin_m
            or item.position_m > route.length_m - options.min_end_margin_m
        ):
            raise SimulationError(
                f"cannot build the SUMO network of {route.name!r}: {item.id} at {item.position_m:g} m is "
                f"closer than "
                f"{options.min_end_margin_m:g} m to an end of the {route.length_m:g} m route"
            )


def layout(route: Route, half_depth_m: float, options: NetgenOptions) -> list[_Node]:
    """Arterial nodes in route order for junctions of the given half depth (stop line to centre) [m]."""
    nodes = [_Node("a.start", 0.0, "end"), _Node("a.end", route.length_m, "end")]
    zones: list[tuple[float, float]] = []
    for item in route.intersections():
        kind: Literal["signal", "stop"] = "signal" if isinstance(item, Signal) else "stop"
        center = item.position_m + half_depth_m
        nodes.append(_Node(item.id, center, kind))
        zones.append(
            (item.position_m - options.merge_margin_m, center + half_depth_m + options.merge_margin_m)
        )
    for k, b in enumerate(route.segment_end_m[:-1]):
        b = float(b)
        if any(lo <= b <= hi for lo, hi in zones):
            continue
        if min(abs(b - n.x_m) for n in nodes) < 1.0:
            continue
        nodes.append(_Node(f"a.{k + 1}", b, "boundary"))
    nodes.sort(key=lambda n: n.x_m)
    return nodes


def _edge_speed_mps(route: Route, x0: float, x1: float) -> float:
    """Speed limit of the segment covering most of [x0, x1]."""
    starts, ends = route.segment_start_m, route.segment_end_m
    overlap = np.clip(np.minimum(ends, x1) - np.maximum(starts, x0), 0.0, None)
    return float(route.segment_speed_limit_mps[int(np.argmax(overlap))])


def _shape(route: Route, x0: float, x1: float) -> str:
    """3-D polyline (y = 0) from x0 to x1 with a point at every segment boundary in between (Route's z)."""
    lo, hi = min(x0, x1), max(x0, x1)
    inner = sorted({float(b) for b in route.segment_end_m[:-1] if lo + 1e-6 < b < hi - 1e-6}, reverse=x1 < x0)
    return " ".join(f"{x:.4f},0,{float(route.elevation_m(x)):.4f}" for x in (x0, *inner, x1))


def write_plain(
    route: Route, nodes: list[_Node], folder: Path, options: NetgenOptions, half_depth_m: float
) -> tuple[list[str], list[str], list[Intersection]]:
    """Write ``net.nod.xml`` and ``net.edg.xml``; return the east/westbound edge ids and intersections."""
    nod = ET.Element("nodes")
    edg = ET.Element("edges")
    arm = options.cross_street_length_m
    intersections: list[Intersection] = []
    for i, n in enumerate(nodes):
        z = float(route.elevation_m(n.x_m))
        attrs = {"id": n.id, "x": f"{n.x_m:.4f}", "y": "0", "z": f"{z:.4f}"}
        if n.kind == "signal":
            attrs["type"] = "traffic_light"
            attrs["tlType"] = "static"
        elif n.kind == "stop":
            attrs["type"] = "allway_stop"
        elif n.kind == "boundary":
            attrs["type"] = "priority"
        ET.SubElement(nod, "node", attrs)
        if n.kind in ("signal", "stop"):
            ids = {k: f"{n.id}.{k}" for k in ("north", "south")}
            for side, y in (("north", arm), ("south", -arm)):
                ET.SubElement(
                    nod, "node", {"id": ids[side], "x": f"{n.x_m:.4f}", "y": f"{y:.1f}", "z": f"{z:.4f}"}
                )
            speed = f"{options.cross_speed_limit_mps:.4f}"
            item = Intersection(
                id=n.id,
                kind=n.kind,
                position_m=n.x_m - half_depth_m,
                center_m=n.x_m,
                north_in=f"{n.id}.n.in",
                north_out=f"{n.id}.n.out",
                south_in=f"{n.id}.s.in",
                south_out=f"{n.id}.s.out",
                east_in=f"E.{i - 1}",
                east_out=f"E.{i}",
            )
            for eid, a, b in (
                (item.north_in, ids["north"], n.id),
                (item.north_out, n.id, ids["north"]),
                (item.south_in, ids["south"], n.id),
                (item.south_out, n.id, ids["south"]),
            ):
                ET.SubElement(edg, "edge", {"id": eid, "from": a, "to": b, "numLanes": "1", "speed": speed})
            intersections.append(item)
    east: list[str] = []
    west: list[str] = []
    for k, (a, b) in enumerate(itertools.pairwise(nodes)):
        x0 = a.x_m + (half_depth_m if a.kind in ("signal", "stop") else 0.0)
        x1 = b.x_m - (half_depth_m if b.kind in ("signal", "stop") else 0.0)
        speed = f"{_edge_speed_mps(route, x0, x1):.4f}"
        lanes = str(route.lanes_per_direction)
        east_id, west_id = f"E.{k}", f"W.{k}"
        ET.SubElement(
            edg,
            "edge",
            {"id": east_id, "from": a.id, "to": b.id, "numLanes": lanes, "speed": speed,
             "shape": _shape(route, a.x_m, b.x_m)},
        )  # fmt: skip
        ET.SubElement(
            edg,
            "edge",
            {"id": west_id, "from": b.id, "to": a.id, "numLanes": lanes, "speed": speed,
             "shape": _shape(route, b.x_m, a.x_m)},
        )  # fmt: skip
        east.append(east_id)
        west.append(west_id)
    write_xml(nod, folder / "net.nod.xml")
    write_xml(edg, folder / "net.edg.xml")
    return east, west[::-1], intersections


def write_xml(root: ET.Element, path: Path) -> None:
    ET.indent(root)
    path.write_text(ET.tostring(root, encoding="unicode", xml_declaration=False) + "\n", encoding="utf-8")


# --- signal programs --------------------------------------------------------------------------------------


def _links(root: ET.Element, tls_id: str) -> dict[int, tuple[str, str]]:
    """linkIndex -> (from edge, direction) of a TLS's connections."""
    out: dict[int, tuple[str, str]] = {}
    for con in root.iter("connection"):
        if con.get("tl") == tls_id:
            out[int(con.get("linkIndex", "-1"))] = (con.get("from", ""), con.get("dir", "s"))
    return out


def write_tll(
    route: Route, root: ET.Element, intersections: list[Intersection], folder: Path, options: NetgenOptions
) -> None:
    signals = {s.id: s for s in route.signals}
    out = ET.Element("tlLogics")
    for item in intersections:
        if item.kind != "signal":
            continue
        links = _links(root, item.id)
        if sorted(links) != list(range(len(links))) or not links:
            raise SimulationError(
                f"the generated signal {item.id} has unexpected link indices {sorted(links)}"
            )
        cross_from = {item.north_in, item.south_in}
        plan = signal_plan(signals[item.id], options)
        logic = ET.SubElement(
            out,
            "tlLogic",
            {"id": item.id, "type": "static", "programID": "0", "offset": f"{plan.offset_s:.3f}"},
        )
        for duration, art, cross in plan.phases:
            chars = []
            for idx in range(len(links)):
                src, direction = links[idx]
                group = cross if src in cross_from else art
                minor = direction.lower() == "l"  # left turns yield to the opposing straight movement
                chars.append("g" if group == "G" and minor else group)
            ET.SubElement(logic, "phase", {"duration": f"{duration:.3f}", "state": "".join(chars)})
    write_xml(out, folder / "net.tll.xml")
