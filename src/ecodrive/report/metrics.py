"""The summary of a run: fuel, time, stops, safety and comfort metrics computed from its trace.

Definitions (all documented for users in ``docs/results.md``):
- a *stop* begins when the speed falls below ``STOP_SPEED_MPS`` after the ego has moved faster than
  ``MOVING_SPEED_MPS`` since the previous stop; the final stop at the route's end is not counted;
- *idle time* is the time spent below ``STOP_SPEED_MPS`` before the end of the route;
- a *red-light violation* is the front bumper crossing a stop line while that signal is red;
- a *STOP-sign violation* is crossing a STOP sign's line without a full stop with the front within
  ``STOP_SIGN_ZONE_M`` before the line since the previous intersection;
- *collisions* count distinct pairs of vehicles (SUMO reports a pair every step while they overlap);
- TTC is gap / closing speed, when closing;
- comfort: ``share_abs_accel_over_2_mps2`` is the share of the steps whose acceleration exceeds
  ``HARSH_ACCEL_MPS2`` in magnitude (2 m/s^2, the comfort deceleration limit of the controller), and
  ``p95_abs_jerk_mps3`` the 95th percentile of the absolute jerk (``max_abs_jerk_mps3`` is its maximum).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd

from ecodrive.defaults import STOPPED_SPEED_MPS
from ecodrive.route import Route

STOP_SPEED_MPS = STOPPED_SPEED_MPS
"""Below this speed the ego is stopped (the controller's own threshold) [m/s]."""
MOVING_SPEED_MPS = 1.0
"""The ego must exceed this speed between two counted stops [m/s]."""
STOP_SIGN_ZONE_M = 3.0
"""A full stop counts for a STOP sign when the front is within this distance before the line [m]."""
HARSH_ACCEL_MPS2 = 2.0
"""An acceleration above this in magnitude counts against comfort: the controller's comfort deceleration
limit, so that its planned stops at exactly that limit do not count [m/s^2]."""
SUMMARY_KEYS: tuple[str, ...] = (
    "case",
    "scenario",
    "seed",
    "backend",
    "fuel_g",
    "fuel_g_hbefa",
    "distance_m",
    "travel_time_s",
    "stops",
    "idle_time_s",
    "collisions",
    "red_light_violations",
    "stop_sign_violations",
    "max_speed_over_limit_mps",
    "max_accel_mps2",
    "min_accel_mps2",
    "max_abs_jerk_mps3",
    "min_gap_m",
    "min_ttc_s",
    "lane_changes",
    "mode_time_s",
)


def count_stops(v_mps: np.ndarray, s_m: np.ndarray, route_length_m: float, end_zone_m: float = 5.0) -> int:
    """Number of stops (see the module docstring)."""
    stops = 0
    moving = False
    for v, s in zip(v_mps, s_m, strict=True):
        if v > MOVING_SPEED_MPS:
            moving = True
        elif v < STOP_SPEED_MPS and moving:
            moving = False
            if s < route_length_m - end_zone_m:
                stops += 1
    return stops


def red_light_violations(route: Route, t_s: np.ndarray, s_m: np.ndarray) -> list[dict[str, Any]]:
    """Every crossing of a stop line on red, with the crossing time interpolated within the step."""
    out = []
    for sig in route.signals:
        idx = np.nonzero((s_m[:-1] < sig.position_m) & (s_m[1:] >= sig.position_m))[0]
        for i in idx:
            frac = (sig.position_m - s_m[i]) / max(s_m[i + 1] - s_m[i], 1e-12)
            t_cross = t_s[i] + frac * (t_s[i + 1] - t_s[i])
            if sig.state_at(t_cross) == "R":
                out.append({"signal_id": sig.id, "t_s": float(t_cross)})
    return out


def stop_sign_violations(route: Route, s_m: np.ndarray, v_mps: np.ndarray) -> list[dict[str, Any]]:
    """Every STOP sign crossed without a full stop just before its line."""
    out = []
    for st in route.stop_signs:
        crossed = np.nonzero((s_m[:-1] < st.position_m) & (s_m[1:] >= st.position_m))[0]
        if len(crossed) == 0:
            continue
        i = int(crossed[0])
        zone = (s_m[: i + 1] >= st.position_m - STOP_SIGN_ZONE_M) & (s_m[: i + 1] <= st.position_m + 1e-6)
        if not np.any(zone & (v_mps[: i + 1] < STOP_SPEED_MPS)):
            out.append({"stop_id": st.id, "s_m": st.position_m})
    return out


def summarise(
    *,
    trace: pd.DataFrame,
    route: Route,
    case: str,
    scenario: str,
    seed: int,
    backend: str,
    collisions: Iterable[tuple[str, str]],
    dt_s: float,
    has_hbefa: bool,
    fuel_density_g_per_l: float = 745.0,
) -> dict[str, Any]:
    """The run's summary (keys :data:`SUMMARY_KEYS`, plus details) from its trace DataFrame."""
    if trace.empty:
        raise ValueError("empty trace: the ego never entered the network")
    t = trace["t_s"].to_numpy(float)
    s = trace["s_m"].to_numpy(float)
    v = trace["v_mps"].to_numpy(float)
    a = trace["a_mps2"].to_numpy(float)
    jerk = trace["jerk_mps3"].to_numpy(float)
    fuel = float(np.sum(trace["fuel_rate_g_s"].to_numpy(float)) * dt_s)
    hb = trace["fuel_rate_hbefa_g_s"].to_numpy(float)
    fuel_hb = float(np.nansum(hb) * dt_s) if has_hbefa else None
    over = v - trace["speed_limit_mps"].to_numpy(float)
    gaps = trace["gap_m"].to_numpy(float)
    lead_v = trace["lead_speed_mps"].to_numpy(float)
    closing = v - lead_v
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where((closing > 1e-6) & np.isfinite(gaps), gaps / closing, np.inf)
    modes = trace["mode"].astype(str).to_numpy()
    mode_time: dict[str, float] = {}
    for m in modes:
        mode_time[m] = mode_time.get(m, 0.0) + dt_s
    lanes = trace["lane"].to_numpy(int)
    red = red_light_violations(route, t, s)
    stop_v = stop_sign_violations(route, s, v)
    pairs = {tuple(sorted(p)) for p in collisions}
    idle = float(np.sum((v < STOP_SPEED_MPS) & (s < route.length_m - 5.0)) * dt_s)
    min_gap = float(np.nanmin(gaps)) if np.any(np.isfinite(gaps)) else None
    min_ttc = float(np.min(ttc)) if np.any(np.isfinite(ttc)) else None

    def r(x: float | None, nd: int = 4) -> float | None:
        return None if x is None or not math.isfinite(x) else round(float(x), nd)

    return {
        "case": case,
        "scenario": scenario,
        "seed": seed,
        "backend": backend,
        "fuel_g": r(fuel),
        "fuel_g_hbefa": r(fuel_hb),
        "distance_m": r(float(s[-1] - s[0]), 3),
        "travel_time_s": r(float(t[-1] - t[0] + dt_s), 3),
        "stops": count_stops(v, s, route.length_m),
        "idle_time_s": r(idle, 3),
        "collisions": len(pairs),
        "red_light_violations": len(red),
        "stop_sign_violations": len(stop_v),
        "max_speed_over_limit_mps": r(max(0.0, float(np.max(over)))),
        "max_accel_mps2": r(float(np.max(a))),
        "min_accel_mps2": r(float(np.min(a))),
        "max_abs_jerk_mps3": r(float(np.max(np.abs(jerk[1:]))) if len(jerk) > 1 else 0.0),
        "p95_abs_jerk_mps3": r(float(np.percentile(np.abs(jerk[1:]), 95.0)) if len(jerk) > 1 else 0.0),
        "share_abs_accel_over_2_mps2": r(float(np.mean(np.abs(a) > HARSH_ACCEL_MPS2 + 1e-6)), 5),
        "min_gap_m": r(min_gap),
        "min_ttc_s": r(min_ttc),
        "lane_changes": int(np.sum(lanes[1:] != lanes[:-1])),
        "mode_time_s": {k: round(val, 3) for k, val in sorted(mode_time.items())},
        "fuel_l_per_100km": r(fuel / fuel_density_g_per_l / max(float(s[-1] - s[0]), 1e-9) * 1e5, 3),
        "collision_pairs": sorted(list(p) for p in pairs),
        "red_light_violation_events": red,
        "stop_sign_violation_events": stop_v,
    }
