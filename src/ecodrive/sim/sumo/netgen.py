"""Scenario -> SUMO network: plain-XML nodes, edges and signal programs, built with ``netconvert`` and cached.

Geometry. The arterial runs along the x axis and route position ``s`` [m] is the x coordinate (netconvert's
coordinate normalisation is off): eastbound (the ego's direction, lanes at y < 0) and westbound (y > 0), with
the scenario's lanes per direction. Nodes sit at segment boundaries (where speed limits change) and at
intersections. The elevation is the Route's piecewise-linear profile: every node has its z, every edge a 3-D
shape with a point at each segment boundary it spans, and after netconvert the z of every arterial lane
(internal lanes of straight movements included) is rewritten from the Route with its 3-D length (netconvert
re-derives the z where it cuts an edge at a junction, which bent the profile where a grade changes at a stop
line). SUMO's slope (``vehicle.getSlope``, degrees) is then ``Route.grade_rad``. A cross street (one lane each
way, :attr:`NetgenOptions.cross_street_length_m` to each side, flat at the junction's elevation) meets the
arterial at every signal and STOP sign.

Stop lines. A junction has a depth (the cross street's width plus the corner radius) and netconvert cuts the
arterial there. The scenario's ``position_m`` is the eastbound stop line, so the junction's centre is placed
at ``position_m`` + half the depth, measured on a first build; the final build has every eastbound stop line
at ``position_m`` (checked to 5 cm). A segment boundary within :attr:`NetgenOptions.merge_margin_m` of a
junction gets no node of its own (a signal on a segment boundary is one node): its grade change stays exact (a
shape point), its speed-limit change moves to the junction (an edge takes the limit of the segment covering
most of it).

Signals. The junction of a signal is a ``traffic_light`` node whose TLS id is the scenario's signal id
(``tl1``). Its static program, written by ecodrive and loaded with ``--tllogic-files``: arterial green
``green_s``, arterial yellow ``yellow_s``, all-red, cross green, cross yellow, all-red (the arterial's red
holds the two all-reds and the cross street's green and yellow); left turns yield (``g``). It starts with the
arterial green and its ``offset`` is ``offset_s``: SUMO's offset is the time at which the program's first
phase begins (modulo the cycle), which is :meth:`ecodrive.route.Signal.state_at`'s convention. STOP signs are
``allway_stop`` junctions.

Caching. Files go to ``<cache root>/<scenario fingerprint>-<hash of generator version and options>/``; the
cache root is ``RunSpec.work_dir`` or ``$XDG_CACHE_HOME/ecodrive/sumo``. A network is built in a temporary
folder and renamed into place, so concurrent runs never see a half-written one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ecodrive.errors import SimulationError
from ecodrive.route import Route, Signal
from ecodrive.scenario import Scenario
from ecodrive.sim.sumo.binaries import find_binary, run_tool
from ecodrive.units import MPH_TO_MPS

GENERATOR_VERSION = "2"
"""Bumped whenever the generated files change for the same scenario (part of the cache key)."""

CACHE_ENV = "XDG_CACHE_HOME"
"""Environment variable of the user's cache folder (``~/.cache`` when unset)."""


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


def default_cache_root() -> Path:
    """``$XDG_CACHE_HOME/ecodrive/sumo`` (``~/.cache/ecodrive/sumo`` when the variable is unset)."""
    base = os.environ.get(CACHE_ENV) or str(Path.home() / ".cache")
    return Path(base) / "ecodrive" / "sumo"


def network_key(scenario: Scenario, options: NetgenOptions) -> str:
    """Cache key: the scenario's fingerprint and a hash of the generator version and options."""
    blob = json.dumps({"v": GENERATOR_VERSION, "options": dataclasses.asdict(options)}, sort_keys=True)
    return f"{scenario.fingerprint()}-{hashlib.sha256(blob.encode()).hexdigest()[:8]}"


def build_network(
    scenario: Scenario,
    cache_root: Path | None = None,
    options: NetgenOptions | None = None,
    bin_dir: Path | None = None,
) -> SumoNetwork:
    """The SUMO network of a scenario, built with netconvert or from the cache. Raises ``SimulationError``."""
    options = options if options is not None else NetgenOptions()
    root = Path(cache_root) if cache_root is not None else default_cache_root()
    folder = root / network_key(scenario, options)
    meta = folder / "network.json"
    if meta.is_file():
        try:
            net = SumoNetwork.from_json(meta.read_text(encoding="utf-8"), folder)
        except (OSError, ValueError, KeyError, TypeError):
            net = None
        if net is not None and net.net_file.is_file():
            return net
        shutil.rmtree(folder, ignore_errors=True)
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".build-{folder.name}-", dir=root))
    except OSError as exc:
        raise SimulationError(f"cannot create the SUMO cache folder {root}: {exc}") from None
    try:
        net = _build_into(scenario, tmp, options, bin_dir)
        (tmp / "network.json").write_text(net.to_json(), encoding="utf-8")
        try:
            os.rename(tmp, folder)
        except OSError:
            if not (folder / "network.json").is_file():
                raise
            # Another process finished the same network first: use it.
        return SumoNetwork.from_json((folder / "network.json").read_text(encoding="utf-8"), folder)
    except OSError as exc:
        raise SimulationError(f"cannot write the SUMO network to {folder}: {exc}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


# --- layout -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Node:
    id: str
    x_m: float
    kind: Literal["end", "boundary", "signal", "stop"]


def _check_spacing(route: Route, options: NetgenOptions) -> None:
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


def _layout(route: Route, half_depth_m: float, options: NetgenOptions) -> list[_Node]:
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


def _write_plain(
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
    _write_xml(nod, folder / "net.nod.xml")
    _write_xml(edg, folder / "net.edg.xml")
    return east, west[::-1], intersections


def _write_xml(root: ET.Element, path: Path) -> None:
    ET.indent(root)
    path.write_text(ET.tostring(root, encoding="unicode", xml_declaration=False) + "\n", encoding="utf-8")


# --- netconvert passes -------------------------------------------------------------------------------------


def _netconvert(folder: Path, options: NetgenOptions, bin_dir: Path | None, tll: bool) -> Path:
    exe = find_binary("netconvert", bin_dir)
    out = folder / "net.net.xml"
    args = [
        str(exe),
        "--node-files", "net.nod.xml",
        "--edge-files", "net.edg.xml",
        "--output-file", out.name,
        "--offset.disable-normalization", "true",
        "--no-turnarounds", "true",
        "--precision", str(options.precision_digits),
        "--xml-validation", "never",
        "--tls.default-type", "static",
    ]  # fmt: skip
    if tll:
        args += ["--tllogic-files", "net.tll.xml"]
    log = run_tool(args, "building the SUMO network (netconvert)", cwd=folder)
    (folder / "netconvert.log").write_text(log, encoding="utf-8")
    if not out.is_file():
        raise SimulationError(f"netconvert reported success but wrote no {out}")
    return out


def _parse_net(net_file: Path) -> ET.Element:
    return _parse_tree(net_file).getroot()


def _lane_end_x(root: ET.Element, edge_id: str) -> float:
    """x of the downstream end of an edge's lanes (its stop line)."""
    for edge in root.iter("edge"):
        if edge.get("id") == edge_id:
            lane = edge.find("lane")
            assert lane is not None
            last = lane.get("shape", "").split()[-1]
            return float(last.split(",")[0])
    raise SimulationError(f"the generated network has no edge {edge_id!r}")


def _links(root: ET.Element, tls_id: str) -> dict[int, tuple[str, str]]:
    """linkIndex -> (from edge, direction) of a TLS's connections."""
    out: dict[int, tuple[str, str]] = {}
    for con in root.iter("connection"):
        if con.get("tl") == tls_id:
            out[int(con.get("linkIndex", "-1"))] = (con.get("from", ""), con.get("dir", "s"))
    return out


def _write_tll(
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
    _write_xml(out, folder / "net.tll.xml")


XSI_NAMESPACE = "http://www.w3.org/2001/XMLSchema-instance"


def _is_arterial(edge_id: str) -> bool:
    return edge_id.startswith(("E.", "W."))


def _fix_arterial_elevation(net_file: Path, route: Route, options: NetgenOptions) -> ET.Element:
    """Rewrite the z of every arterial lane (straight internal lanes included) from the Route; return the
    root.

    netconvert keeps a plain edge's 3-D shape, but where it cuts an edge at a junction it re-derives the z of
    the cut point from nearby shape points and the node, which bends the profile where a grade changes at a
    stop line. Rewriting the lanes' z (with a point at each segment boundary) and their 3-D lengths makes
    SUMO's slope equal ``Route.grade_rad`` along the whole arterial, junctions included.
    """
    tree = _parse_tree(net_file)
    root = tree.getroot()
    straight_internal = {
        con.get("via", "")
        for con in root.iter("connection")
        if _is_arterial(con.get("from", "")) and _is_arterial(con.get("to", "")) and con.get("via")
    }
    bounds = [float(b) for b in route.segment_end_m[:-1]]
    digits = options.precision_digits
    for edge in root.iter("edge"):
        eid = edge.get("id", "")
        for lane in edge.iter("lane"):
            if not (_is_arterial(eid) or lane.get("id") in straight_internal):
                continue
            pts = [tuple(float(c) for c in p.split(",")) for p in lane.get("shape", "").split()]
            xs = [p[0] for p in pts]
            ys = [p[1] for p in pts]
            lo, hi = min(xs), max(xs)
            extra = [b for b in bounds if lo + 1e-6 < b < hi - 1e-6 and min(abs(b - x) for x in xs) > 1e-3]
            merged = sorted([*xs, *extra], reverse=xs[-1] < xs[0])
            order = np.argsort(xs)
            new_y = np.interp(merged, np.asarray(xs)[order], np.asarray(ys)[order])
            new_z = route.elevation_m(np.asarray(merged))
            lane.set("shape", " ".join(f"{x:.{digits}f},{y:.{digits}f},{z:.{digits}f}" for x, y, z in
                                       zip(merged, new_y, new_z, strict=True)))  # fmt: skip
            d = np.sqrt(np.diff(merged) ** 2 + np.diff(new_y) ** 2 + np.diff(new_z) ** 2)
            lane.set("length", f"{float(d.sum()):.{digits}f}")
    ET.register_namespace("xsi", XSI_NAMESPACE)
    tmp = net_file.with_suffix(".tmp")
    tree.write(tmp, encoding="UTF-8", xml_declaration=True)
    os.replace(tmp, net_file)
    return root


def _parse_tree(net_file: Path) -> ET.ElementTree:
    try:
        return ET.parse(net_file)
    except (ET.ParseError, OSError) as exc:
        raise SimulationError(f"cannot read the generated network {net_file}: {exc}") from None


def _build_into(
    scenario: Scenario, folder: Path, options: NetgenOptions, bin_dir: Path | None
) -> SumoNetwork:
    route = Route.from_scenario(scenario)
    _check_spacing(route, options)
    if not route.intersections():
        east, west, inters = _write_plain(route, _layout(route, 0.0, options), folder, options, 0.0)
        net_file = _netconvert(folder, options, bin_dir, tll=False)
        root = _fix_arterial_elevation(net_file, route, options)
        return _network(route, folder, net_file, east, west, inters, root)
    # Pass 1: junction centres at the stop lines, to measure the junction depth and the TLS link indices.
    first = route.intersections()[0]
    east, west, inters = _write_plain(route, _layout(route, 0.0, options), folder, options, 0.0)
    root = _parse_net(_netconvert(folder, options, bin_dir, tll=False))
    probe = next(i for i in inters if i.id == first.id)
    half_depth = first.position_m - _lane_end_x(root, probe.east_in)
    if not 0.5 < half_depth < 50.0:
        raise SimulationError(f"unexpected junction depth {2 * half_depth:.2f} m in the generated network")
    # Pass 2: centres moved so that the eastbound stop lines are at the scenario's positions; own signal
    # programs.
    east, west, inters = _write_plain(route, _layout(route, half_depth, options), folder, options, half_depth)
    root = _parse_net(_netconvert(folder, options, bin_dir, tll=False))
    _write_tll(route, root, inters, folder, options)
    net_file = _netconvert(folder, options, bin_dir, tll=True)
    root = _fix_arterial_elevation(net_file, route, options)
    net = _network(route, folder, net_file, east, west, inters, root)
    for item in net.intersections:
        err = _lane_end_x(root, item.east_in) - item.position_m
        if abs(err) > 0.05:
            raise SimulationError(f"the stop line of {item.id} is {err:+.2f} m off its scenario position")
    for sig in route.signals:
        logic = next((t for t in root.iter("tlLogic") if t.get("id") == sig.id), None)
        if logic is None:
            raise SimulationError(f"the generated network lacks the signal program of {sig.id}")
    return net


def _network(
    route: Route,
    folder: Path,
    net_file: Path,
    east: list[str],
    west: list[str],
    inters: list[Intersection],
    root: ET.Element,
) -> SumoNetwork:
    return SumoNetwork(
        folder=folder,
        net_file=net_file,
        eastbound_edges=tuple(east),
        westbound_edges=tuple(west),
        intersections=tuple(inters),
        length_m=route.length_m,
        lanes_per_direction=route.lanes_per_direction,
        lane_count=sum(1 for _ in root.iter("lane")),
    )
