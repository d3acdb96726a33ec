"""The high-level controller with a lead and a signal (Figures 7 and 9): follow it, stop behind it at a red light,
and never let a V2I plan push the ego closer than car following allows."""

from __future__ import annotations

import itertools

from ecodrive.cases import get_case
from ecodrive.control.types import LeadVehicle, Observation
from ecodrive.route import Route
from ecodrive.sim.backend import SignalView
from ecodrive.sim.runner import build_controller, controller_params
from ecodrive.sim.v2x import spat_from_views
from ecodrive.vehicle import dynamics
from ecodrive.vehicle.params import get_preset
from tests.control.test_supervisor_v2i import corridor

CAR = get_preset("midsize_sedan")


def _views(route: Route, s_m: float, t_s: float) -> tuple[SignalView, ...]:
    from ecodrive.control.types import SignalProgram

    return tuple(
        SignalView(
            sig.id,
            sig.position_m - s_m,
            sig.state_at(t_s),
            t_s + sig.time_to_switch_s(t_s),
            SignalProgram(sig.cycle_s, sig.green_s, sig.yellow_s, sig.offset_s),
        )
        for sig in route.signals
        if sig.position_m >= s_m
    )


def _drive(case: str, lead_pos_m, lead_speed_mps, t0_s: float, s0_m: float, v0_mps: float, t_end_s: float):
    """Closed loop of the controller on the corridor with a scripted lead (rear position and speed over time)."""
    sc = corridor(t0_s, (0.0, 0.0, 0.0))
    route = Route.from_scenario(sc)
    params = controller_params(sc, CAR, 0.1)
    ctrl = build_controller(get_case(case), sc, route, CAR, params, s_start_m=0.0)
    t, s, v, a = t0_s, s0_m, v0_mps, 0.0
    rows = []
    while t < t_end_s:
        gap = lead_pos_m(t) - s
        lead = LeadVehicle("lead", gap, lead_speed_mps(t), 0.0) if gap < params.sensor_range_m else None
        obs = Observation(
            t_s=t,
            s_m=s,
            speed_mps=v,
            accel_mps2=a,
            lane_index=0,
            n_lanes=2,
            speed_limit_mps=route.speed_limit_at(s),
            grade_rad=route.grade_at(s),
            route_length_m=route.length_m,
            lead=lead,
            spat=spat_from_views(_views(route, s, t), t, params.spat_range_m),
        )
        cmd = ctrl.step(obs)
        s, v, a = dynamics.step(CAR, s, v, cmd.accel_mps2, route.grade_at(s), 0.1)
        t = round(t + 0.1, 6)
        rows.append((t, s, v, a, gap, cmd.mode, float(cmd.safety_override)))
    return rows


def test_follows_the_lead_and_stops_behind_it_at_a_red_light() -> None:
    # first signal at 400 m: cycle 60 s, green 25 s from offset 0 -> red from 29 s to 60 s. A lead queued at
    # the red light stands with its rear at 392 m (and, broken down, stays there after the green); the ego
    # arrives at 12 m/s from 150 m at t = 30 s.
    rows = _drive("acc", lambda t: 392.0, lambda t: 0.0, 30.0, 150.0, 12.0, 90.0)
    gaps = [r[4] for r in rows]
    assert min(gaps) > 2.0, "closer than the standstill margin"
    _t, s, v, _a, gap, mode, _o = rows[-1]
    assert v < 0.1 and 2.0 < gap < 10.0, f"stopped with a {gap:.1f} m gap"
    assert s < 400.0, "the ego must not reach the stop line"
    assert mode == "acc"
    assert sum(r[6] for r in rows) == 0, "the safety layer should not be needed"


def test_v2i_never_pushes_closer_than_car_following() -> None:
    # the light ahead (1000 m) is green for a while and PaG would speed up to pass it; a slow lead (8 m/s) 30 m
    # ahead keeps the ego at car following's gap and speed instead
    rows = _drive("cacc", lambda t: 230.0 + 8.0 * (t - 2.0), lambda t: 8.0, 2.0, 200.0, 8.0, 18.0)
    desired = 3.0 + 0.9 * 8.0  # CACC's gap at 8 m/s
    assert min(r[4] for r in rows) > desired - 1.0
    _t, _s, v, _a, gap, _m, _o = rows[-1]
    assert abs(gap - desired) < 1.5 and abs(v - 8.0) < 0.5
    assert sum(r[6] for r in rows) == 0
    jerk = [abs(b[3] - a[3]) / 0.1 for a, b in itertools.pairwise(rows)]
    assert max(jerk) <= 2.5 * 2.0 + 1e-6, "the acceleration chattered between the modes"
