"""The generated SUMO network matches the scenario: geometry, lanes, limits, elevation, signals, STOPs."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from ecodrive.route import Route
from ecodrive.scenario import Scenario, load_scenario, scenario_from_dict
from ecodrive.sim.sumo.netgen import NetgenOptions, SumoNetwork, build_network

pytestmark = pytest.mark.sumo

SMALL = {
    "name": "netgen-small",
    "route": {
        "lanes_per_direction": 3,
        "start_elevation_m": 100.0,
        "segments": [
            {"length_m": 600.0, "speed_limit_mph": 30, "end_elevation_m": 106.0},
            {"length_m": 400.0, "speed_limit_kmh": 60, "end_elevation_m": 98.0},
            {"length_m": 500.0, "speed_limit_mph": 25, "end_elevation_m": 103.0},
        ],
        # A signal 3 m after a segment boundary (the boundary falls inside its junction) and a STOP sign.
        "signals": [{"id": "main", "position_m": 603.0, "cycle_s": 70.0, "green_s": 30.0, "yellow_s": 3.5}],
        "stop_signs": [{"position_m": 1250.0}],
    },
}


def _lanes(net: SumoNetwork) -> dict[str, ET.Element]:
    root = ET.parse(net.net_file).getroot()
    return {lane.get("id", ""): lane for lane in root.iter("lane")}


def _points(lane: ET.Element) -> np.ndarray:
    return np.array([[float(c) for c in p.split(",")] for p in lane.get("shape", "").split()])


@pytest.fixture(scope="module")
def arlington(tmp_path_factory: pytest.TempPathFactory) -> tuple[Scenario, Route, SumoNetwork]:
    sc = load_scenario("arlington")
    return sc, Route.from_scenario(sc), build_network(sc, tmp_path_factory.mktemp("net"))


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Scenario, Route, SumoNetwork]:
    sc = scenario_from_dict(SMALL)
    return sc, Route.from_scenario(sc), build_network(sc, tmp_path_factory.mktemp("net"))


@pytest.mark.parametrize("which", ["arlington", "small"])
def test_arterial_spans_the_route_with_its_lanes(which: str, request: pytest.FixtureRequest) -> None:
    sc, route, net = request.getfixturevalue(which)
    lanes = _lanes(net)
    n = sc.route.lanes_per_direction
    for edge in (*net.eastbound_edges, *net.westbound_edges):
        assert [f"{edge}_{k}" in lanes for k in range(n + 1)] == [True] * n + [False]
    first = _points(lanes[f"{net.eastbound_edges[0]}_0"])
    last = _points(lanes[f"{net.eastbound_edges[-1]}_0"])
    assert first[0, 0] == pytest.approx(0.0, abs=1e-3)
    assert last[-1, 0] == pytest.approx(route.length_m, abs=1e-3)
    # Eastbound lanes lie south of the centre line (right-hand traffic), westbound north.
    assert all(first[:, 1] < 0) and all(_points(lanes[f"{net.westbound_edges[0]}_0"])[:, 1] > 0)
    for item in net.intersections:
        for edge in (item.north_in, item.north_out, item.south_in, item.south_out):
            assert f"{edge}_0" in lanes and f"{edge}_1" not in lanes


@pytest.mark.parametrize("which", ["arlington", "small"])
def test_eastbound_length_along_lanes_is_the_3d_route_length(
    which: str, request: pytest.FixtureRequest
) -> None:
    _sc, route, net = request.getfixturevalue(which)
    root = ET.parse(net.net_file).getroot()
    lanes = _lanes(net)
    vias = {
        con.get("via")
        for con in root.iter("connection")
        if con.get("from") in net.eastbound_edges
        and con.get("fromLane") == "0"
        and con.get("to") in net.eastbound_edges
    }
    total = sum(float(lanes[f"{e}_0"].get("length", "0")) for e in net.eastbound_edges)
    total += sum(float(lanes[v].get("length", "0")) for v in vias if v)
    lengths = route.segment_end_m - route.segment_start_m
    expected = float(np.sum(np.hypot(lengths, np.diff(route.boundary_elevation_m))))
    assert total == pytest.approx(expected, abs=0.05)


@pytest.mark.parametrize("which", ["arlington", "small"])
def test_lane_elevations_follow_the_route_profile(which: str, request: pytest.FixtureRequest) -> None:
    _sc, route, net = request.getfixturevalue(which)
    lanes = _lanes(net)
    bounds = route.segment_end_m[:-1]
    checked = 0
    for lane_id, lane in lanes.items():
        if not lane_id.startswith(("E.", "W.")):
            continue
        pts = _points(lane)
        assert np.allclose(pts[:, 2], route.elevation_m(pts[:, 0]), atol=1e-3), lane_id
        lo, hi = pts[:, 0].min(), pts[:, 0].max()
        for b in bounds[(bounds > lo + 1e-3) & (bounds < hi - 1e-3)]:  # every grade change is a shape point
            assert np.min(np.abs(pts[:, 0] - b)) < 1e-3, (lane_id, b)
        checked += 1
    assert checked >= 2 * len(net.eastbound_edges)


@pytest.mark.parametrize("which", ["arlington", "small"])
def test_speed_limits_match_the_route_away_from_junctions(which: str, request: pytest.FixtureRequest) -> None:
    _sc, route, net = request.getfixturevalue(which)
    lanes = _lanes(net)
    margin = NetgenOptions().merge_margin_m + 1.0
    centres = np.array([i.center_m for i in net.intersections])
    samples = 0
    for edge in (*net.eastbound_edges, *net.westbound_edges):
        for k in range(net.lanes_per_direction):
            lane = lanes[f"{edge}_{k}"]
            xs = _points(lane)[:, 0]
            for s in np.arange(xs.min() + margin, xs.max() - margin, 25.0):
                if np.any(np.abs(route.segment_end_m - s) < margin) or np.any(np.abs(centres - s) < 20.0):
                    continue
                assert float(lane.get("speed", "0")) == pytest.approx(
                    float(route.speed_limit_mps(s)), abs=1e-3
                )
                samples += 1
    assert samples > 100


@pytest.mark.parametrize("which", ["arlington", "small"])
def test_stop_lines_are_at_the_scenario_positions(which: str, request: pytest.FixtureRequest) -> None:
    _sc, route, net = request.getfixturevalue(which)
    lanes = _lanes(net)
    assert [i.id for i in net.intersections] == [i.id for i in route.intersections()]
    for item, ref in zip(net.intersections, route.intersections(), strict=True):
        assert item.position_m == pytest.approx(ref.position_m, abs=1e-6)
        for k in range(net.lanes_per_direction):
            assert _points(lanes[f"{item.east_in}_{k}"])[-1, 0] == pytest.approx(ref.position_m, abs=0.05)
            assert _points(lanes[f"{item.east_out}_{k}"])[0, 0] > ref.position_m + 5.0


def test_signals_and_stop_signs_are_typed_junctions_with_own_programs(
    arlington: tuple[Scenario, Route, SumoNetwork],
) -> None:
    _sc, route, net = arlington
    root = ET.parse(net.net_file).getroot()
    types = {j.get("id"): j.get("type") for j in root.iter("junction")}
    for sig in route.signals:
        assert types[sig.id] == "traffic_light"
    for stop in route.stop_signs:
        assert types[stop.id] == "allway_stop"
    # tl1 sits on a segment boundary (650 m): one junction there, not a second node for the boundary.
    xs = {j.get("id"): float(j.get("x", "nan")) for j in root.iter("junction") if j.get("type") != "internal"}
    near_tl1 = [jid for jid, x in xs.items() if abs(x - 650.0) < 30.0 and not jid.startswith("tl1.")]
    assert near_tl1 == ["tl1"]
    logics = {t.get("id"): t for t in root.iter("tlLogic")}
    assert sorted(logics) == sorted(s.id for s in route.signals)
    for sig in route.signals:
        logic = logics[sig.id]
        phases = [(float(p.get("duration", "0")), p.get("state", "")) for p in logic.iter("phase")]
        assert math.fsum(d for d, _ in phases) == pytest.approx(sig.cycle_s)
        assert float(logic.get("offset", "-1")) == pytest.approx(sig.offset_s)
        # The eastbound straight movement is green for green_s, yellow for yellow_s, red for the rest.
        east_link = next(
            int(c.get("linkIndex", "-1"))
            for c in root.iter("connection")
            if c.get("tl") == sig.id and c.get("from") in net.eastbound_edges and c.get("dir") == "s"
        )
        green = math.fsum(d for d, st in phases if st[east_link] == "G")
        yellow = math.fsum(d for d, st in phases if st[east_link] == "y")
        assert (green, yellow) == (pytest.approx(sig.green_s), pytest.approx(sig.yellow_s))
        # Never green for the arterial and the cross street at once.
        cross = [
            int(c.get("linkIndex", "-1"))
            for c in root.iter("connection")
            if c.get("tl") == sig.id and c.get("from", "").startswith(f"{sig.id}.")
        ]
        for _d, st in phases:
            assert not (st[east_link] in "Gg" and any(st[k] in "Gg" for k in cross))


def test_cached_network_is_reused_and_keyed_by_the_scenario(tmp_path: Path) -> None:
    sc = scenario_from_dict(SMALL)
    first = build_network(sc, tmp_path)
    stamp = first.net_file.stat().st_mtime_ns
    again = build_network(sc, tmp_path)
    assert again == first and again.net_file.stat().st_mtime_ns == stamp
    other = build_network(scenario_from_dict({**SMALL, "name": "netgen-other"}), tmp_path)
    assert other.folder != first.folder
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".build-")]
