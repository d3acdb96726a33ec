"""The high-level controller without traffic (the paper's Figure 6), in closed loop on the kinematic backend."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ecodrive.cases import get_case
from ecodrive.route import Route
from ecodrive.scenario import Scenario, load_scenario, scenario_from_dict
from ecodrive.sim.runner import run_case


def corridor(depart_s: float, offsets: tuple[float, float, float]) -> Scenario:
    """1.9 km, three signals of different cycles and a STOP sign; the ego departs at ``depart_s``."""
    data: dict[str, Any] = {
        "name": "corridor",
        "route": {
            "lanes_per_direction": 2,
            "segments": [
                {"length_m": 700.0, "speed_limit_mph": 35, "end_elevation_m": 8.0},
                {"length_m": 600.0, "speed_limit_mph": 45, "end_elevation_m": -4.0},
                {"length_m": 600.0, "speed_limit_mph": 30},
            ],
            "signals": [
                {
                    "position_m": 400.0,
                    "cycle_s": 60.0,
                    "green_s": 25.0,
                    "yellow_s": 4.0,
                    "offset_s": offsets[0],
                },
                {
                    "position_m": 1000.0,
                    "cycle_s": 90.0,
                    "green_s": 40.0,
                    "yellow_s": 4.0,
                    "offset_s": offsets[1],
                },
                {
                    "position_m": 1700.0,
                    "cycle_s": 75.0,
                    "green_s": 30.0,
                    "yellow_s": 3.0,
                    "offset_s": offsets[2],
                },
            ],
            "stop_signs": [{"position_m": 1350.0}],
        },
        "ego": {"depart_s": depart_s},
    }
    return scenario_from_dict(data, "corridor")


def _check_stops_on_the_line(df: Any, route: Route) -> None:
    """Every full stop before an intersection is within 0.5 m of its line (and never beyond it)."""
    v, s = df["v_mps"].to_numpy(), df["s_m"].to_numpy()
    stopped = v < 0.1
    starts = np.nonzero(stopped & ~np.concatenate([[False], stopped[:-1]]))[0]
    lines = np.array([x.position_m for x in route.intersections()])
    for i in starts:
        ahead = lines[lines >= s[i] - 1e-6]
        if len(ahead) and ahead[0] - s[i] < 5.0:  # a stop at an intersection (not behind traffic)
            assert 0.0 <= ahead[0] - s[i] <= 0.5, f"stopped {ahead[0] - s[i]:.2f} m before a line"


@settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    depart=st.floats(0.0, 240.0),
    o1=st.floats(0.0, 59.9),
    o2=st.floats(0.0, 89.9),
    o3=st.floats(0.0, 74.9),
)
def test_v2i_never_runs_a_red_or_a_stop_sign(depart: float, o1: float, o2: float, o3: float) -> None:
    sc = corridor(round(depart, 1), (o1, o2, o3))
    result = run_case(sc, get_case("v2i"), backend="kinematic")
    s = result.summary
    assert s["red_light_violations"] == 0, s["red_light_violation_events"]
    assert s["stop_sign_violations"] == 0
    assert s["max_speed_over_limit_mps"] <= 0.05
    df = result.trace.to_pandas()
    _check_stops_on_the_line(df, Route.from_scenario(sc))
    # the full 5 s wait at the STOP sign
    at_sign = (np.abs(df["s_m"].to_numpy() - 1350.0) < 0.6) & (df["v_mps"].to_numpy() < 0.1)
    assert at_sign.sum() * 0.1 >= 5.0 - 1e-6


@pytest.fixture(scope="module")
def arlington_cases() -> dict[str, Any]:
    sc = load_scenario("arlington")
    return {c: run_case(sc, get_case(c), backend="kinematic") for c in ("eco-cruise", "v2i")}


def test_case2_uses_less_fuel_than_case1(arlington_cases: dict[str, Any]) -> None:
    f1 = arlington_cases["eco-cruise"].summary["fuel_g"]
    f2 = arlington_cases["v2i"].summary["fuel_g"]
    assert f2 < f1
    assert arlington_cases["v2i"].summary["stops"] < arlington_cases["eco-cruise"].summary["stops"]


def test_modes_and_their_changes_are_logged(arlington_cases: dict[str, Any]) -> None:
    r = arlington_cases["v2i"]
    modes = set(r.summary["mode_time_s"])
    assert {"eco-cruise", "pass-at-green", "eco-stop"} <= modes
    assert r.mode_log and all(e.reason for e in r.mode_log)
    trace_modes = r.trace.to_pandas()["mode"].to_numpy()
    changes = int(np.sum(trace_modes[1:] != trace_modes[:-1]))
    assert changes == len(r.mode_log) - 1  # the first entry is the start


def test_v2i_comfort(arlington_cases: dict[str, Any]) -> None:
    s = arlington_cases["v2i"].summary
    assert s["max_accel_mps2"] <= 1.5 + 1e-6
    assert s["min_accel_mps2"] >= -2.5


@pytest.mark.sumo
@settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    depart=st.floats(0.0, 240.0), o1=st.floats(0.0, 59.9), o2=st.floats(0.0, 89.9), o3=st.floats(0.0, 74.9)
)
def test_v2i_on_sumo_never_runs_a_red(depart: float, o1: float, o2: float, o3: float) -> None:
    sc = corridor(round(depart, 1), (o1, o2, o3))
    s = run_case(sc, get_case("v2i"), backend="sumo").summary
    assert s["red_light_violations"] == 0 and s["stop_sign_violations"] == 0 and s["collisions"] == 0
