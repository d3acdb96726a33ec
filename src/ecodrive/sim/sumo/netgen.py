"""Scenario -> SUMO network: plain-XML nodes, edges and signal programs, built with ``netconvert`` and cached.

The pieces: :mod:`~ecodrive.sim.sumo.plain_xml` lays out the arterial, its cross streets and the signal programs
as plain XML (the arterial along x, route position ``s`` = x, the Route's elevation as z), the passes of
:mod:`~ecodrive.sim.sumo.netconvert` build the network and rewrite the arterial's elevation from the Route (SUMO's
slope is then ``Route.grade_rad``), and :mod:`~ecodrive.sim.sumo.network` describes the result.

Stop lines. A junction has a depth (the cross street's width plus the corner radius) and netconvert cuts the
arterial there. The scenario's ``position_m`` is the eastbound stop line, so the junction's centre is placed
at ``position_m`` + half the depth, measured on a first build; the final build has every eastbound stop line
at ``position_m`` (checked to 5 cm). A segment boundary within :attr:`NetgenOptions.merge_margin_m` of a
junction gets no node of its own (a signal on a segment boundary is one node): its grade change stays exact (a
shape point), its speed-limit change moves to the junction (an edge takes the limit of the segment covering
most of it).

Caching. Files go to ``<cache root>/<scenario fingerprint>-<hash of generator version and options>/``; the
cache root is ``RunSpec.work_dir`` or ``$XDG_CACHE_HOME/ecodrive/sumo``. A network is built in a temporary
folder and renamed into place, so concurrent runs never see a half-written one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from ecodrive.errors import SimulationError
from ecodrive.route import Route
from ecodrive.scenario import Scenario
from ecodrive.sim.sumo.netconvert import fix_arterial_elevation, lane_end_x, netconvert, parse_net
from ecodrive.sim.sumo.network import Intersection, NetgenOptions, SumoNetwork
from ecodrive.sim.sumo.plain_xml import PhasePlan, check_spacing, layout, signal_plan, write_plain, write_tll

__all__ = [
    "CACHE_ENV",
    "GENERATOR_VERSION",
    "Intersection",
    "NetgenOptions",
    "PhasePlan",
    "SumoNetwork",
    "build_network",
    "default_cache_root",
    "network_key",
    "signal_plan",
]

GENERATOR_VERSION = "2"
"""Bumped whenever the generated files change for the same scenario (part of the cache key)."""

CACHE_ENV = "XDG_CACHE_HOME"
"""Environment variable of the user's cache folder (``~/.cache`` when unset)."""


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


def _build_into(
    scenario: Scenario, folder: Path, options: NetgenOptions, bin_dir: Path | None
) -> SumoNetwork:
    route = Route.from_scenario(scenario)
    check_spacing(route, options)
    if not route.intersections():
        east, west, inters = write_plain(route, layout(route, 0.0, options), folder, options, 0.0)
        net_file = netconvert(folder, options, bin_dir, tll=False)
        root = fix_arterial_elevation(net_file, route, options)
        return _network(route, folder, net_file, east, west, inters, root)
    # Pass 1: junction centres at the stop lines, to measure the junction depth and the TLS link indices.
    first = route.intersections()[0]
    east, west, inters = write_plain(route, layout(route, 0.0, options), folder, options, 0.0)
    root = parse_net(netconvert(folder, options, bin_dir, tll=False))
    probe = next(i for i in inters if i.id == first.id)
    half_depth = first.position_m - lane_end_x(root, probe.east_in)
    if not 0.5 < half_depth < 50.0:
        raise SimulationError(f"unexpected junction depth {2 * half_depth:.2f} m in the generated network")
    # Pass 2: centres moved so that the eastbound stop lines are at the scenario's positions; own signal
    # programs.
    east, west, inters = write_plain(route, layout(route, half_depth, options), folder, options, half_depth)
    root = parse_net(netconvert(folder, options, bin_dir, tll=False))
    write_tll(route, root, inters, folder, options)
    net_file = netconvert(folder, options, bin_dir, tll=True)
    root = fix_arterial_elevation(net_file, route, options)
    net = _network(route, folder, net_file, east, west, inters, root)
    for item in net.intersections:
        err = lane_end_x(root, item.east_in) - item.position_m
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
