"""Background traffic generation (pure Python: no SUMO needed)."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from ecodrive.scenario import TrafficSpec
from ecodrive.sim.sumo.demand import (
    TRAFFIC_VTYPES,
    DemandOptions,
    generate_traffic,
    speed_perturbations,
    write_traffic,
)
from ecodrive.sim.sumo.netgen import Intersection, SumoNetwork


def _network(tmp: Path = Path("/nonexistent")) -> SumoNetwork:
    inter = Intersection(
        "tl1", "signal", 500.0, 507.2, "tl1.n.in", "tl1.n.out", "tl1.s.in", "tl1.s.out", "E.0", "E.1"
    )
    return SumoNetwork(
        folder=tmp,
        net_file=tmp / "net.net.xml",
        eastbound_edges=("E.0", "E.1"),
        westbound_edges=("W.1", "W.0"),
        intersections=(inter,),
        length_m=1000.0,
        lanes_per_direction=2,
        lane_count=40,
    )


TRAFFIC = TrafficSpec(
    arterial_veh_per_hour=900, cross_veh_per_hour=200, v2v_share=0.6, erratic_share=0.3, seed=7
)


def test_same_seed_same_traffic_other_seed_other_traffic() -> None:
    a = generate_traffic(TRAFFIC, _network(), seed=7, horizon_s=1800.0)
    b = generate_traffic(TRAFFIC, _network(), seed=7, horizon_s=1800.0)
    c = generate_traffic(TRAFFIC, _network(), seed=8, horizon_s=1800.0)
    assert a.vehicles == b.vehicles
    assert [(v.id, v.depart_s) for v in a.vehicles] != [(v.id, v.depart_s) for v in c.vehicles]


def test_flows_and_shares_match_the_scenario() -> None:
    horizon = 3 * 3600.0
    d = generate_traffic(TRAFFIC, _network(), seed=3, horizon_s=horizon)
    hours = horizon / 3600.0
    east = [v for v in d.vehicles if v.route_id == "r.east"]
    north = [v for v in d.vehicles if v.route_id == "r.tl1.nb"]
    assert len(east) / hours == pytest.approx(900, rel=0.06)
    assert len(north) / hours == pytest.approx(200, rel=0.15)
    assert {v.depart_lane for v in east} == {0, 1}
    types = [TRAFFIC_VTYPES[v.vtype_id] for v in d.vehicles]
    assert np.mean([t.v2v for t in types]) == pytest.approx(0.6, abs=0.03)
    assert np.mean([t.erratic for t in types]) == pytest.approx(0.3, abs=0.03)
    erratic = [v.speed_factor for v, t in zip(d.vehicles, types, strict=True) if t.erratic]
    normal = [v.speed_factor for v, t in zip(d.vehicles, types, strict=True) if not t.erratic]
    assert np.std(erratic) > 1.5 * np.std(normal)


def test_headways_in_a_lane_respect_the_minimum_and_times_are_sorted() -> None:
    d = generate_traffic(TRAFFIC.model_copy(update={"arterial_veh_per_hour": 3000}), _network(), 1, 3600.0)
    times = [v.depart_s for v in d.vehicles]
    assert times == sorted(times)
    for lane in (0, 1):
        t = np.array([v.depart_s for v in d.vehicles if v.route_id == "r.east" and v.depart_lane == lane])
        assert np.diff(t).min() >= DemandOptions().min_headway_s - 0.1 - 1e-9


def test_arterial_departures_do_not_depend_on_the_cross_traffic() -> None:
    a = generate_traffic(TRAFFIC, _network(), 5, 1800.0)
    b = generate_traffic(TRAFFIC.model_copy(update={"cross_veh_per_hour": 900.0}), _network(), 5, 1800.0)
    east = [(v.id, v.depart_s, v.vtype_id) for v in a.vehicles if v.route_id == "r.east"]
    assert east == [(v.id, v.depart_s, v.vtype_id) for v in b.vehicles if v.route_id == "r.east"]


def test_no_eastbound_departure_in_the_ego_lane_around_its_start() -> None:
    d = generate_traffic(
        TRAFFIC.model_copy(update={"arterial_veh_per_hour": 3000}), _network(), 2, 900.0, ego_depart_s=300.0
    )
    lo, hi = DemandOptions().ego_clear_window_s
    near = [v for v in d.vehicles if v.route_id == "r.east" and 300.0 - lo <= v.depart_s <= 300.0 + hi]
    assert near and all(v.depart_lane != 0 for v in near)


def test_perturbations_are_a_function_of_seed_and_vehicle() -> None:
    opts = DemandOptions()
    a = list(speed_perturbations(4, "east.3", 100.0, opts))
    assert a == list(speed_perturbations(4, "east.3", 100.0, opts))
    assert a != list(speed_perturbations(4, "east.4", 100.0, opts))
    times = [t for t, _f in a]
    lo, hi = opts.erratic_speed_factor_range
    assert times == sorted(times) and times[0] > 100.0
    assert all(lo <= f <= hi for _t, f in a)
    assert np.mean(np.diff(times)) == pytest.approx(opts.perturbation_interval_s, rel=0.25)


def test_route_file_lists_types_routes_and_vehicles(tmp_path: Path) -> None:
    d = generate_traffic(TRAFFIC, _network(tmp_path), 7, 600.0)
    path = tmp_path / "traffic.rou.xml"
    write_traffic(d, path)
    root = ET.parse(path).getroot()
    assert {t.get("id") for t in root.iter("vType")} == set(TRAFFIC_VTYPES)
    assert {r.get("id") for r in root.iter("route")} == set(d.routes)
    vehicles = list(root.iter("vehicle"))
    assert [v.get("id") for v in vehicles] == [v.id for v in d.vehicles]
    departs = [float(v.get("depart", "nan")) for v in vehicles]
    assert departs == sorted(departs)


def test_importing_the_sumo_package_does_not_import_sumo() -> None:
    code = (
        "import sys, ecodrive.sim.sumo\n"
        "print(sorted(m for m in ('libsumo', 'traci', 'sumolib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
