"""SumoBackend without traffic: a SUMO-driven ego over arlington, an ecodrive-driven ego, the all-way stop."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ecodrive.route import Route
from ecodrive.scenario import Scenario, load_scenario, scenario_from_dict
from ecodrive.sim.backend import EgoControl, EgoView, RunSpec
from ecodrive.sim.sumo import SumoBackend
from ecodrive.sim.sumo.signals import LINK_STATE
from ecodrive.vehicle.params import get_preset

pytestmark = pytest.mark.sumo

DT = 0.1


def _spec(sc: Scenario, work: Path, **kw: Any) -> RunSpec:
    base: dict[str, Any] = {"seed": 42, "with_traffic": False, "work_dir": work}
    return RunSpec(
        scenario=sc, route=Route.from_scenario(sc), vehicle=get_preset("midsize_sedan"), **(base | kw)
    )


@dataclass
class SumoDrivenRun:
    views: list[EgoView]
    raw_states: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    """Per signal: (time, SUMO's state of the eastbound straight link) at every step from t = 0."""
    raw_next_tls: list[tuple[tuple[str, int, float, str], ...]] = field(default_factory=list)
    """SUMO's ``getNextTLS`` for the ego at every view (empty while it is not in the network)."""


@pytest.fixture(scope="module")
def sumo_driven(tmp_path_factory: pytest.TempPathFactory) -> SumoDrivenRun:
    import libsumo

    sc = load_scenario("arlington")
    backend = SumoBackend()
    backend.start(_spec(sc, tmp_path_factory.mktemp("sumo"), ego_driver="sumo"))
    net = backend.network
    link: dict[str, int] = {}
    for item in net.intersections:
        if item.kind == "signal":
            controlled = libsumo.trafficlight.getControlledLinks(item.id)
            link[item.id] = next(
                i for i, links in enumerate(controlled) if links[0][0] == f"{item.east_in}_0"
            )
    run = SumoDrivenRun(views=[], raw_states={k: [] for k in link})
    try:
        for _ in range(int(1500 / DT)):
            view = backend.read()
            run.views.append(view)
            run.raw_next_tls.append(
                libsumo.vehicle.getNextTLS("ego") if view.entered and not view.arrived else ()
            )
            for tls, k in link.items():
                run.raw_states[tls].append((view.t_s, libsumo.trafficlight.getRedYellowGreenState(tls)[k]))
            if view.arrived:
                break
            backend.apply(None)
            backend.advance()
    finally:
        backend.close()
    return run


def test_sumo_driven_ego_enters_on_time_and_completes_the_route(sumo_driven: SumoDrivenRun) -> None:
    sc = load_scenario("arlington")
    views = sumo_driven.views
    first = next(v for v in views if v.entered)
    assert all(not v.entered for v in views if v.t_s <= sc.ego.depart_s)
    assert first.t_s == pytest.approx(sc.ego.depart_s + DT)
    assert first.speed_mps == 0.0 and first.lane_index == sc.ego.lane_index
    assert first.s_m == pytest.approx(
        get_preset("midsize_sedan").length_m, abs=0.2
    )  # SUMO's "base" departure
    assert views[-1].arrived and views[-1].s_m == pytest.approx(sc.length_m)
    driving = [v for v in views if v.entered and not v.arrived]
    assert (
        driving[-1].s_m > sc.length_m - driving[-1].speed_mps * DT - 0.1
    )  # last reading within one step of the end
    assert np.all(np.diff([v.s_m for v in driving]) >= -1e-9)
    assert not any(v.collisions for v in views)


def test_sumo_driven_ego_fuel_is_plausible(sumo_driven: SumoDrivenRun) -> None:
    sc = load_scenario("arlington")
    fuel_g = sum(v.fuel_rate_hbefa_g_s or 0.0 for v in sumo_driven.views if v.entered and not v.arrived) * DT
    litres_per_100km = fuel_g / get_preset("midsize_sedan").fuel_density_g_per_l / (sc.length_m / 100_000)
    assert 6.0 < litres_per_100km < 10.0


def test_sumo_slope_equals_route_grade(sumo_driven: SumoDrivenRun) -> None:
    route = Route.from_scenario(load_scenario("arlington"))
    length = get_preset("midsize_sedan").length_m
    bounds = route.segment_end_m[:-1]
    errors = []
    for v in sumo_driven.views:
        if not v.entered or v.arrived:
            continue
        # SUMO's slope is the pitch between the vehicle's front and back: compare where both are on one
        # segment.
        if np.any((bounds > v.s_m - length - 0.2) & (bounds < v.s_m + 0.2)):
            continue
        errors.append(v.extra["slope_deg"] - math.degrees(float(route.grade_rad(v.s_m))))
    assert len(errors) > 3000
    assert np.max(np.abs(errors)) < 0.01


def test_sumo_signal_states_equal_the_route_signals_every_step(sumo_driven: SumoDrivenRun) -> None:
    route = Route.from_scenario(load_scenario("arlington"))
    for sig in route.signals:
        states = sumo_driven.raw_states[sig.id]
        assert states[-1][0] - states[0][0] > 2 * sig.cycle_s
        # After the step that ended at t, SUMO shows the state of that step, i.e. of time t - dt/2.
        mismatches = [(t, s) for t, s in states if t > 0 and LINK_STATE[s] != sig.state_at(t - DT / 2)]
        assert mismatches == []


def test_signal_views_carry_state_switch_time_and_program(sumo_driven: SumoDrivenRun) -> None:
    route = Route.from_scenario(load_scenario("arlington"))
    sigs = {s.id: s for s in route.signals}
    seen = 0
    for v, raw in zip(sumo_driven.views, sumo_driven.raw_next_tls, strict=True):
        if not v.entered or v.arrived:
            continue
        ahead = [s for s in route.signals if s.position_m >= v.s_m]
        assert [sv.signal_id for sv in v.signals] == [s.id for s in ahead]
        for sv, (_tls, _link, sumo_dist, _st) in zip(v.signals, raw, strict=True):
            sig = sigs[sv.signal_id]
            assert sv.state == sig.state_at(v.t_s)
            assert sv.next_switch_s == pytest.approx(v.t_s + sig.time_to_switch_s(v.t_s), abs=1e-6)
            # Horizontal distance (like s_m); SUMO's own is along the 3-D lanes: longer by < 0.1 % on these
            # grades.
            assert sv.distance_m == pytest.approx(sig.position_m - v.s_m, abs=1e-6)
            assert 0.0 <= sumo_dist - sv.distance_m < 1e-3 * sv.distance_m + 0.01
            assert sv.program is not None
            assert (sv.program.cycle_s, sv.program.green_s, sv.program.yellow_s) == (
                sig.cycle_s,
                sig.green_s,
                sig.yellow_s,
            )
            assert sv.program.offset_s == pytest.approx(sig.offset_s, abs=1e-6)
            seen += 1
    assert seen > 5000


# --- ecodrive drives the ego
# -------------------------------------------------------------------------------------

STRAIGHT = {
    "name": "straight",
    "route": {
        "lanes_per_direction": 2,
        "segments": [{"length_m": 400.0, "speed_limit_mph": 30}, {"length_m": 400.0, "speed_limit_mph": 30}],
        "stop_signs": [{"position_m": 400.0}],
    },
    "ego": {"depart_s": 2.0},
}


def _drive(
    backend: SumoBackend, policy: Any, max_t_s: float = 300.0
) -> list[tuple[EgoView, EgoControl | None]]:
    """read -> policy(view) -> apply -> advance until the ego arrives; returns (view, control) pairs."""
    out = []
    while True:
        view = backend.read()
        if view.arrived or view.t_s > max_t_s:
            out.append((view, None))
            return out
        control = policy(view) if view.entered else None
        backend.apply(control)
        out.append((view, control))
        backend.advance()


def test_imposed_speeds_are_obeyed_literally_with_ballistic_positions(tmp_path: Path) -> None:
    sc = scenario_from_dict({**STRAIGHT, "route": {**STRAIGHT["route"], "stop_signs": []}})
    limit = float(Route.from_scenario(sc).speed_limit_mps(0.0))

    def policy(v: EgoView) -> EgoControl:
        # 0 -> 1.3 x the speed limit in 1 m/s^2 ramps and a 9 m/s^2 drop: beyond SUMO's own limits for the
        # ego.
        target = min(1.3 * limit, 1.0 * (v.t_s - 2.0))
        if 25.0 <= v.t_s < 25.5:
            target = max(0.0, v.speed_mps - 0.9)
        return EgoControl(speed_mps=target, accel_mps2=0.0)

    backend = SumoBackend()
    backend.start(_spec(sc, tmp_path))
    try:
        trace = _drive(backend, policy)
    finally:
        backend.close()
    pairs = [(v, c) for v, c in trace if v.entered and not v.arrived]
    assert max(v.speed_mps for v, _ in pairs) == pytest.approx(1.3 * limit)
    for (v0, c0), (v1, _c1) in itertools.pairwise(pairs):
        assert c0 is not None
        assert v1.speed_mps == pytest.approx(c0.speed_mps, abs=1e-9)
        # Ballistic update: ds = (v_old + v_new) / 2 dt (SUMO moves along the 3-D lane; flat here).
        assert v1.s_m - v0.s_m == pytest.approx((v0.speed_mps + v1.speed_mps) / 2 * DT, abs=1e-6)
    assert trace[-1][0].arrived


def test_lane_change_is_executed_on_the_next_step_and_sumo_can_take_over(tmp_path: Path) -> None:
    sc = scenario_from_dict({**STRAIGHT, "route": {**STRAIGHT["route"], "stop_signs": []}})
    changed_at: list[float] = []

    def policy(v: EgoView) -> EgoControl | None:
        if v.t_s > 40.0:
            return None  # SUMO's driver takes the ego back
        lane_change = 1 if 10.0 <= v.t_s < 10.05 else (-1 if 20.0 <= v.t_s < 20.05 else 0)
        if lane_change:
            changed_at.append(v.t_s)
        return EgoControl(speed_mps=min(8.0, v.speed_mps + 0.2), accel_mps2=2.0, lane_change=lane_change)

    backend = SumoBackend()
    backend.start(_spec(sc, tmp_path))
    try:
        trace = _drive(backend, policy)
    finally:
        backend.close()
    lanes = {round(v.t_s, 1): v.lane_index for v, _ in trace if v.entered and not v.arrived}
    assert changed_at == [10.0, 20.0]
    assert lanes[10.0] == 0 and lanes[10.1] == 1 and lanes[19.9] == 1 and lanes[20.1] == 0
    # Released to SUMO at 40 s: its driver accelerates beyond the 8 m/s ecodrive held.
    after = [v.speed_mps for v, _ in trace if v.entered and not v.arrived and v.t_s > 45.0]
    assert max(after) > 11.0


def _stop_sign_policy(stop_line_m: float, wait_s: float, log: dict[str, Any]) -> Any:
    """Stop 0.3 m before the line at 2 m/s^2, wait, then hand the crossing to SUMO and accelerate to 1.4 x
    limit."""

    def policy(v: EgoView) -> EgoControl:
        d = stop_line_m - v.s_m
        if "stopped_at" not in log:
            v_stop = math.sqrt(2.0 * 2.0 * max(d - 0.3, 0.0))
            target = min(12.0, v.speed_mps + 0.15, v_stop)
            if v.lead is not None:
                target = min(target, max(0.0, (v.lead.gap_m - 4.0) / 1.5))
            if d < 1.0 and v.speed_mps < 0.01:
                log["stopped_at"] = v.t_s
                log["stop_s_m"] = v.s_m
            return EgoControl(speed_mps=target, accel_mps2=0.0)
        waited = v.t_s - log["stopped_at"]
        if waited < wait_s:
            log.setdefault("clear", []).append(v.junction_clear)
            return EgoControl(speed_mps=0.0, accel_mps2=0.0)
        return EgoControl(speed_mps=min(16.0, v.speed_mps + 0.15), accel_mps2=1.5, cross_junction=True)

    return policy


def test_all_way_stop_crossing_is_handed_to_sumo_then_control_returns(tmp_path: Path) -> None:
    sc = scenario_from_dict(STRAIGHT)
    log: dict[str, Any] = {}
    backend = SumoBackend()
    backend.start(_spec(sc, tmp_path))
    try:
        trace = _drive(backend, _stop_sign_policy(400.0, 5.0, log))
    finally:
        backend.close()
    assert log["stop_s_m"] == pytest.approx(399.7, abs=0.05)
    assert log["clear"] and all(log["clear"])  # no traffic: the junction is always clear
    assert all(v.junction_clear for v, _ in trace)
    assert trace[-1][0].arrived
    # Once past the junction, ecodrive's command (1.4 x the 13.4 m/s limit) is obeyed again: speed mode 32.
    late = [(v, c) for v, c in trace if v.entered and not v.arrived and v.s_m > 450.0]
    assert max(v.speed_mps for v, _ in late) == pytest.approx(16.0)


def test_read_and_apply_before_the_ego_enters_are_harmless(tmp_path: Path) -> None:
    sc = scenario_from_dict({**STRAIGHT, "ego": {"depart_s": 5.0}})
    backend = SumoBackend()
    backend.start(_spec(sc, tmp_path))
    try:
        for _ in range(50):
            view = backend.read()
            assert not view.entered and not view.arrived
            backend.apply(EgoControl(speed_mps=10.0, accel_mps2=0.0))
            backend.advance()
        backend.advance()  # the step that begins at depart_s inserts the ego
        assert backend.read().entered and backend.read().t_s == pytest.approx(5.1)
        assert backend.departures() == []
    finally:
        backend.close()


def test_all_way_stop_with_cross_traffic_waits_for_its_turn(tmp_path: Path) -> None:
    sc = scenario_from_dict(
        {
            **STRAIGHT,
            "route": {**STRAIGHT["route"], "lanes_per_direction": 1},
            "traffic": {"arterial_veh_per_hour": 300, "cross_veh_per_hour": 600, "seed": 1},
            "ego": {"depart_s": 60.0},
        }
    )
    log: dict[str, Any] = {}
    backend = SumoBackend()
    backend.start(_spec(sc, tmp_path, seed=1, with_traffic=True, max_time_s=600.0))
    try:
        trace = _drive(backend, _stop_sign_policy(400.0, 5.0, log), max_t_s=400.0)
    finally:
        backend.close()
    assert log["stop_s_m"] == pytest.approx(399.7, abs=0.05)
    assert not all(log["clear"])  # cross traffic had the right of way at some point while the ego waited
    assert trace[-1][0].arrived
    assert not any(v.collisions for v, _ in trace)


def test_glosa_device_equips_a_sumo_driven_ego(tmp_path: Path) -> None:
    from ecodrive.cases import GlosaOptions

    sc = load_scenario("arlington")

    def stops(glosa: GlosaOptions | None) -> int:
        backend = SumoBackend()
        backend.start(_spec(sc, tmp_path, ego_driver="sumo", glosa=glosa))
        try:
            trace = _drive(backend, lambda _v: None, max_t_s=1500.0)
        finally:
            backend.close()
        speeds = [v.speed_mps for v, _ in trace if v.entered and not v.arrived and v.s_m > 10.0]
        return sum(1 for a, b in itertools.pairwise(speeds) if a >= 0.1 > b)

    assert stops(GlosaOptions(range_m=500.0, min_speed_mps=5.0)) < stops(None)
