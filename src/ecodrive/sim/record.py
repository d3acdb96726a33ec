"""What a run records each simulation step: one row of the trace (:data:`ecodrive.report.trace.TRACE_COLUMNS`).

A row holds the ego's state as the backend reports it, the command in effect (mode, realised acceleration, the
mode's reference speed, whether the safety layer overrode it), the map where the ego is (speed limit, grade, the
next STOP sign), what is around it (the lead, the next signal's state and time to switch) and the fuel rates of
ecodrive's model and, with SUMO, of HBEFA.
"""

from __future__ import annotations

import math
from typing import Any

from ecodrive.control.types import Observation
from ecodrive.route import Route
from ecodrive.sim.backend import EgoView


def trace_row(
    view: EgoView,
    route: Route,
    mode: str,
    a: float,
    a_prev: float,
    dt: float,
    fuel_rate: float,
    v_ref: float,
    obs: Observation | None,
    override: bool,
) -> dict[str, Any]:
    """The trace row of one step: ``a`` the realised acceleration after ``a_prev`` one step ``dt`` before,
    ``fuel_rate`` ecodrive's fuel rate [g/s]; the map lookups come from ``obs`` when the controller observed
    this step, else from the route."""
    nan = math.nan
    s = view.s_m
    lead = view.lead
    sig = view.signals[0] if view.signals else None
    if obs is not None:  # the map lookups the observation already made
        speed_limit, grade = obs.speed_limit_mps, obs.grade_rad
        stop_distance = obs.next_stop_sign.distance_m if obs.next_stop_sign is not None else nan
    else:
        speed_limit, grade = route.speed_limit_at(s), route.grade_at(s)
        stop = route.next_stop_sign(s - 0.5)
        stop_distance = (stop.position_m - s) if stop is not None else nan
    hbefa = view.fuel_rate_hbefa_g_s
    return {
        "t_s": round(view.t_s, 6),
        "s_m": s,
        "lane": view.lane_index,
        "v_mps": view.speed_mps,
        "a_mps2": a,
        "jerk_mps3": (a - a_prev) / dt,
        "mode": mode,
        "v_ref_mps": v_ref,
        "speed_limit_mps": speed_limit,
        "grade_rad": grade,
        "lead_id": lead.id if lead else "",
        "gap_m": lead.gap_m if lead else nan,
        "lead_speed_mps": lead.speed_mps if lead else nan,
        "lead_accel_mps2": lead.accel_mps2 if lead else nan,
        "signal_id": sig.signal_id if sig else "",
        "signal_distance_m": sig.distance_m if sig else nan,
        "signal_state": sig.state if sig else "",
        "signal_time_to_switch_s": (sig.next_switch_s - view.t_s) if sig else nan,
        "stop_sign_distance_m": stop_distance,
        "fuel_rate_g_s": fuel_rate,
        "fuel_rate_hbefa_g_s": hbefa if hbefa is not None else nan,
        "safety_override": override,
    }
