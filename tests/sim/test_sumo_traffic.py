"""SumoBackend with traffic on arlington: identical traffic across cases, perception, collisions."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.backend import EgoControl, EgoView, RunSpec
from ecodrive.sim.sumo import TRAFFIC_VTYPES, SumoBackend
from ecodrive.sim.sumo.demand import DemandOptions, TrafficVehicle, speed_perturbations
from ecodrive.vehicle.params import get_preset

pytestmark = pytest.mark.sumo

END_S = 300.0
"""Each run covers the first 300 s (the ego enters at 120 s)."""


@dataclass
class Run:
    views: list[EgoView]
    departures: list[tuple[str, float]]
    scheduled: list[tuple[str, float]]
    demand: tuple[TrafficVehicle, ...]
    positions_end: dict[str, tuple[float, float]]
    """Position of every vehicle at the end."""
    speed_factors_end: dict[str, float]
    lead_checks: list[tuple[float, float, bool, bool]]
    """(view gap, gap from SUMO positions, view v2v, v2v of the lead's vType) at some steps."""


def _run(work: Path, driver: str, policy: Any, seed: int = 42, read_neighbours: bool = True) -> Run:
    import libsumo

    sc = load_scenario("arlington")
    spec = RunSpec(
        scenario=sc,
        route=Route.from_scenario(sc),
        vehicle=get_preset("midsize_sedan"),
        seed=seed,
        with_traffic=True,
        ego_driver=driver,  # type: ignore[arg-type]
        work_dir=work,
        max_time_s=900.0,
        read_neighbours=read_neighbours,
    )
    backend = SumoBackend()
    backend.start(spec)
    views: list[EgoView] = []
    checks = []
    try:
        while backend.read().t_s < END_S:
            view = backend.read()
            views.append(view)
            if view.entered and not view.arrived:
                if view.lead is not None and len(views) % 10 == 0:
                    x_lead = libsumo.vehicle.getPosition(view.lead.id)[0]
                    gap = x_lead - libsumo.vehicle.getLength(view.lead.id) - view.s_m
                    v2v = TRAFFIC_VTYPES[libsumo.vehicle.getTypeID(view.lead.id)].v2v
                    checks.append((view.lead.gap_m, gap, view.lead.v2v, v2v))
                backend.apply(policy(view))
            backend.advance()
        ids = libsumo.vehicle.getIDList()
        positions = {vid: libsumo.vehicle.getPosition(vid) for vid in ids}
        factors = {vid: libsumo.vehicle.getSpeedFactor(vid) for vid in ids}
        demand = backend.traffic_demand(spec, backend.network).vehicles
        scheduled = [(v.id, v.depart_s) for v in demand]
        return Run(views, backend.departures(), scheduled, demand, positions, factors, checks)
    finally:
        backend.close()


def _cautious(view: EgoView) -> EgoControl:
    """At most 8 m/s, keeps a 2 s gap, stops for red and yellow lights 3 m early."""
    target = min(8.0, view.speed_mps + 0.1)
    if view.lead is not None:
        target = min(target, max(0.0, (view.lead.gap_m - 5.0) / 2.0))
    nxt = view.signals[0] if view.signals else None
    if nxt is not None and nxt.state != "G" and nxt.distance_m < 60.0:
        target = min(target, max(0.0, (nxt.distance_m - 3.0) / 3.0))
    return EgoControl(speed_mps=max(0.0, min(target, view.speed_mps + 0.3)), accel_mps2=0.0)


def _blind(view: EgoView) -> EgoControl:
    """15 m/s whatever is ahead: red lights and queues included."""
    return EgoControl(speed_mps=min(15.0, view.speed_mps + 0.2), accel_mps2=2.0)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Run]:
    work = tmp_path_factory.mktemp("sumo")
    return {
        "cautious": _run(work, "ecodrive", _cautious),
        "cautious_again": _run(work, "ecodrive", _cautious),
        "cautious_no_neighbours": _run(work, "ecodrive", _cautious, read_neighbours=False),
        "sumo": _run(work, "sumo", lambda _view: None),
        "blind": _run(work, "ecodrive", _blind),
    }


def test_same_seed_gives_identical_departures(runs: dict[str, Run]) -> None:
    a, b = runs["cautious"], runs["cautious_again"]
    assert len(a.departures) > 100
    assert a.departures == b.departures
    assert a.positions_end == b.positions_end  # the whole run is reproducible


def test_departures_do_not_depend_on_the_ego(runs: dict[str, Run]) -> None:
    reference = runs["cautious"].departures
    for name in ("sumo", "blind"):
        assert runs[name].departures == reference, name
    # Every vehicle entered at its scheduled time (no insertion delayed), in order.
    horizon = {vid: t for vid, t in runs["cautious"].scheduled if t < END_S - 0.05}
    assert dict(reference) == pytest.approx(horizon, abs=1e-6)


def test_traffic_the_ego_never_meets_is_identical_across_cases(runs: dict[str, Run]) -> None:
    a, b = runs["cautious"], runs["sumo"]
    others = [vid for vid in a.positions_end if vid.startswith("west.") or ".nb." in vid or ".sb." in vid]
    assert len(others) > 30
    assert {vid: a.positions_end[vid] for vid in others} == {vid: b.positions_end.get(vid) for vid in others}
    ego_a, ego_b = a.positions_end["ego"], b.positions_end["ego"]
    assert abs(ego_a[0] - ego_b[0]) > 100.0  # the two egos did behave differently


def test_blind_ego_collision_is_detected_and_reported(runs: dict[str, Run]) -> None:
    views = runs["blind"].views
    collisions = {c for v in views for c in v.collisions}
    assert collisions, "a blind 15 m/s ego into a red-light queue must collide"
    background = {vid for vid, _t in runs["blind"].departures}
    for collider, victim, kind in collisions:
        assert "ego" in (collider, victim)
        assert ({collider, victim} - {"ego"}) <= background
        assert kind in ("collision", "junction")
    first = next(i for i, v in enumerate(views) if v.collisions)
    assert all(v.entered and not v.arrived for v in views[first:])  # warned, not teleported or removed


def test_safe_egos_have_no_collision(runs: dict[str, Run]) -> None:
    for name in ("cautious", "sumo"):
        assert not any(v.collisions for v in runs[name].views), name


def test_lead_gap_and_v2v_flag_come_from_sumo(runs: dict[str, Run]) -> None:
    checks = runs["cautious"].lead_checks
    assert len(checks) > 20
    for view_gap, sumo_gap, view_v2v, type_v2v in checks:
        assert view_gap == pytest.approx(sumo_gap, abs=1e-6)
        assert view_v2v == type_v2v
    lead_views = [v for v in runs["cautious"].views if v.lead is not None]
    assert all(0.0 < v.lead.gap_m <= 150.0 for v in lead_views if v.lead is not None)


def test_neighbours_are_on_the_other_lane_with_signed_gaps(runs: dict[str, Run]) -> None:
    views = [v for v in runs["cautious"].views if v.entered and not v.arrived]
    assert any(v.left_leader is not None for v in views) and any(v.left_follower is not None for v in views)
    for v in views:
        if v.lane_index == 0:
            assert v.right_leader is None and v.right_follower is None
        for other in (v.left_leader, v.left_follower):
            if other is not None:
                assert -10.0 < other.gap_m <= 150.0


def test_speed_factors_follow_the_demand_and_the_erratic_perturbations(runs: dict[str, Run]) -> None:
    run = runs["cautious"]
    options = DemandOptions()
    erratic = normal = 0
    for vehicle in run.demand:
        if vehicle.id not in run.speed_factors_end:
            continue
        factor = run.speed_factors_end[vehicle.id]
        if TRAFFIC_VTYPES[vehicle.vtype_id].erratic:
            events = speed_perturbations(42, vehicle.id, vehicle.depart_s, options)
            applied = [f for t, f in events if t <= END_S + 1e-9]
            if applied:
                assert factor == pytest.approx(applied[-1], abs=1e-9)
                erratic += 1
        else:
            assert factor == pytest.approx(vehicle.speed_factor, abs=1e-9)
            normal += 1
    assert erratic > 10 and normal > 10


def test_not_reading_neighbours_leaves_them_out_and_changes_nothing_else(runs: dict[str, Run]) -> None:
    """``RunSpec(read_neighbours=False)`` (cases without lane changes): no adjacent-lane vehicles in the views,
    the same leads and the same simulation otherwise."""
    full, lean = runs["cautious"], runs["cautious_no_neighbours"]
    assert any(v.left_leader is not None for v in full.views)
    for v in lean.views:
        assert (v.left_leader, v.left_follower, v.right_leader, v.right_follower) == (None, None, None, None)
    assert [(v.t_s, v.s_m, v.lead) for v in lean.views] == [(v.t_s, v.s_m, v.lead) for v in full.views]
    assert lean.positions_end == full.positions_end
