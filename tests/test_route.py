"""Route lookups (speed limit, grade, elevation) and fixed-time signal timing against hand-worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ecodrive.route import Route, Signal
from ecodrive.scenario import load_scenario, scenario_from_dict

MPH = 0.44704


@pytest.fixture(scope="module")
def route() -> Route:
    """Three segments:  [0, 300) 25 mph, 0 -> 3 m (+1 %);  [300, 700) 45 mph, 3 -> -1 m (-1 %);
    [700, 1000) 35 mph, flat (no end elevation given).
    Signals listed out of route order, one without an id."""
    return Route.from_scenario(
        scenario_from_dict(
            {
                "name": "hand",
                "route": {
                    "lanes_per_direction": 2,
                    "start_elevation_m": 0.0,
                    "segments": [
                        {"length_m": 300.0, "speed_limit_mph": 25, "end_elevation_m": 3.0},
                        {"length_m": 400.0, "speed_limit_mph": 45, "end_elevation_m": -1.0},
                        {"length_m": 300.0, "speed_limit_mph": 35},
                    ],
                    "signals": [
                        {
                            "id": "main",
                            "position_m": 600.0,
                            "cycle_s": 90.0,
                            "green_s": 40.0,
                            "yellow_s": 4.0,
                        },
                        {
                            "position_m": 250.0,
                            "cycle_s": 60.0,
                            "green_s": 25.0,
                            "yellow_s": 5.0,
                            "offset_s": 10.0,
                        },
                    ],
                    "stop_signs": [{"position_m": 850.0}],
                },
            }
        )
    )


# --- lookups -----------------------------------------------------------------------------------------------


def test_length_lanes_and_segment_bounds(route: Route) -> None:
    assert route.name == "hand"
    assert route.length_m == 1000.0
    assert route.lanes_per_direction == 2
    np.testing.assert_array_equal(route.segment_start_m, [0.0, 300.0, 700.0])
    np.testing.assert_array_equal(route.segment_end_m, [300.0, 700.0, 1000.0])


@pytest.mark.parametrize(
    ("s_m", "limit_mph"),
    [
        (0.0, 25),
        (150.0, 25),
        (299.999, 25),
        (300.0, 45),  # a boundary belongs to the segment after it
        (500.0, 45),
        (700.0, 35),
        (999.0, 35),
        (1000.0, 35),  # the end of the route: last segment
        (1500.0, 35),  # beyond the end: clamped to the last segment
        (-10.0, 25),  # before the start: clamped to the first segment
    ],
)
def test_speed_limit_at_and_between_boundaries(route: Route, s_m: float, limit_mph: float) -> None:
    assert float(route.speed_limit_mps(s_m)) == pytest.approx(limit_mph * MPH)


def test_lookups_are_vectorised(route: Route) -> None:
    s = np.array([[0.0, 350.0], [750.0, 1000.0]])
    lim = route.speed_limit_mps(s)
    assert lim.shape == (2, 2)
    np.testing.assert_allclose(lim / MPH, [[25, 45], [35, 35]])
    assert route.grade_rad(s).shape == (2, 2)
    assert route.elevation_m(s).shape == (2, 2)


@pytest.mark.parametrize(
    ("s_m", "grade"),
    [(0.0, 3.0 / 300.0), (299.0, 0.01), (300.0, -4.0 / 400.0), (699.0, -0.01), (700.0, 0.0), (1000.0, 0.0)],
)
def test_grade_is_constant_within_a_segment(route: Route, s_m: float, grade: float) -> None:
    assert float(route.grade_rad(s_m)) == pytest.approx(math.atan(grade), abs=1e-15)


@pytest.mark.parametrize(
    ("s_m", "elevation_m"),
    [
        (0.0, 0.0),
        (150.0, 1.5),  # half-way up the +1 % segment
        (300.0, 3.0),
        (500.0, 1.0),  # 3 m - 200 m x 1 %
        (700.0, -1.0),
        (850.0, -1.0),  # flat last segment keeps the previous elevation
        (1000.0, -1.0),
    ],
)
def test_elevation_is_linear_between_segment_ends(route: Route, s_m: float, elevation_m: float) -> None:
    assert float(route.elevation_m(s_m)) == pytest.approx(elevation_m, abs=1e-12)


def test_elevation_and_grade_agree(route: Route) -> None:
    s = np.linspace(1.0, 999.0, 200)
    slope = np.gradient(route.elevation_m(s), s)
    inside = np.abs(s[:, None] - np.array([300.0, 700.0])[None, :]).min(axis=1) > 10.0
    np.testing.assert_allclose(np.tan(route.grade_rad(s))[inside], slope[inside], atol=1e-9)


@pytest.mark.parametrize(
    ("s0_m", "s1_m", "limit_mph"),
    [
        (100.0, 200.0, 25),  # inside one segment
        (250.0, 350.0, 25),  # spans 25 -> 45: the lower one
        (400.0, 800.0, 35),  # spans 45 -> 35
        (100.0, 900.0, 25),  # spans all three
        (300.0, 700.0, 45),  # exactly one segment, boundary to boundary
        (299.0, 700.0, 25),  # starts 1 m before the boundary
        (800.0, 400.0, 35),  # reversed interval
        (500.0, 500.0, 45),  # a point
    ],
)
def test_speed_limit_between(route: Route, s0_m: float, s1_m: float, limit_mph: float) -> None:
    assert float(route.speed_limit_between_mps(s0_m, s1_m)) == pytest.approx(limit_mph * MPH)


def test_speed_limit_between_takes_arrays(route: Route) -> None:
    out = route.speed_limit_between_mps(np.array([100.0, 400.0, 750.0]), np.array([200.0, 800.0, 900.0]))
    np.testing.assert_allclose(out / MPH, [25, 35, 35])


def test_speed_limit_between_broadcasts_a_scalar_end(route: Route) -> None:
    out = route.speed_limit_between_mps(np.array([100.0, 400.0, 750.0]), 800.0)
    np.testing.assert_allclose(out / MPH, [25, 35, 35])


# --- signals and STOP signs ---------------------------------------------------------------------------------


def test_signals_sorted_by_position_with_default_ids(route: Route) -> None:
    assert [(s.id, s.position_m) for s in route.signals] == [("tl2", 250.0), ("main", 600.0)]
    assert [(s.id, s.position_m) for s in route.stop_signs] == [("stop1", 850.0)]
    assert [x.id for x in route.intersections()] == ["tl2", "main", "stop1"]
    sig = route.signals[0]
    assert (sig.cycle_s, sig.green_s, sig.yellow_s, sig.offset_s, sig.red_s) == (60.0, 25.0, 5.0, 10.0, 30.0)


@pytest.mark.parametrize(
    ("s_m", "signal_id", "stop_id"),
    [
        (0.0, "tl2", "stop1"),
        (250.0, "tl2", "stop1"),  # at the stop line: still the next one
        (250.01, "main", "stop1"),
        (600.0, "main", "stop1"),
        (700.0, None, "stop1"),
        (850.0, None, "stop1"),
        (850.5, None, None),
    ],
)
def test_next_signal_and_next_stop_sign(
    route: Route, s_m: float, signal_id: str | None, stop_id: str | None
) -> None:
    sig = route.next_signal(s_m)
    stop = route.next_stop_sign(s_m)
    assert (sig.id if sig else None) == signal_id
    assert (stop.id if stop else None) == stop_id


# Hand-worked cycle, offset 10 s: green [10, 35), yellow [35, 40), red [40, 70), green again at 70 s.
OFFSET_SIGNAL = Signal("a", 250.0, cycle_s=60.0, green_s=25.0, yellow_s=5.0, offset_s=10.0)


@pytest.mark.parametrize(
    ("t_s", "state", "to_switch_s", "next_green_s"),
    [
        (0.0, "R", 10.0, 10.0),  # before the first green: red of the previous cycle
        (9.5, "R", 0.5, 10.0),
        (10.0, "G", 25.0, 10.0),  # a green begins now
        (20.0, "G", 15.0, 70.0),
        (34.75, "G", 0.25, 70.0),
        (35.0, "Y", 5.0, 70.0),
        (39.5, "Y", 0.5, 70.0),
        (40.0, "R", 30.0, 70.0),
        (69.0, "R", 1.0, 70.0),
        (70.0, "G", 25.0, 70.0),
        (130.0, "G", 25.0, 130.0),
        (-20.0, "R", 30.0, 10.0),  # negative times follow the same cycle
    ],
)
def test_signal_with_offset_against_hand_worked_cycle(
    t_s: float, state: str, to_switch_s: float, next_green_s: float
) -> None:
    assert OFFSET_SIGNAL.state_at(t_s) == state
    assert OFFSET_SIGNAL.time_to_switch_s(t_s) == pytest.approx(to_switch_s)
    assert OFFSET_SIGNAL.next_green_start_s(t_s) == pytest.approx(next_green_s)


def test_signal_whose_green_wraps_the_cycle_end() -> None:
    # offset 50 s, cycle 60 s, green 30 s: green [50, 80) = [50, 60) + [0, 20) of each cycle, yellow [20, 24).
    sig = Signal("w", 100.0, cycle_s=60.0, green_s=30.0, yellow_s=4.0, offset_s=50.0)
    assert [sig.state_at(t) for t in (0.0, 19.9, 20.0, 23.9, 24.0, 49.9, 50.0, 59.9)] == list("GGYYRRGG")
    assert sig.time_to_switch_s(0.0) == pytest.approx(20.0)
    assert sig.time_to_switch_s(24.0) == pytest.approx(26.0)
    assert sig.next_green_start_s(0.0) == pytest.approx(50.0)
    assert sig.green_windows(0.0, 60.0) == [(0.0, 20.0), (50.0, 80.0)]


def test_green_windows_against_hand_worked_cycle() -> None:
    sig = OFFSET_SIGNAL
    assert sig.green_windows(0.0, 120.0) == [(10.0, 35.0), (70.0, 95.0)]
    # A window already open at t0 is cut at t0; the last one keeps its true end.
    assert sig.green_windows(20.0, 80.0) == [(20.0, 35.0), (70.0, 95.0)]
    # A green that ends exactly at t0 is over.
    assert sig.green_windows(35.0, 69.0) == []
    assert sig.green_windows(35.0, 70.0) == [(70.0, 95.0)]
    # Zero offset: green at 0, 90, 180 s.
    zero = Signal("z", 600.0, cycle_s=90.0, green_s=40.0, yellow_s=4.0, offset_s=0.0)
    assert zero.green_windows(0.0, 200.0) == [(0.0, 40.0), (90.0, 130.0), (180.0, 220.0)]


def test_signal_timing_is_self_consistent_over_many_cycles() -> None:
    for sig in (OFFSET_SIGNAL, Signal("b", 1.0, 97.0, 41.0, 4.0, 33.0)):
        windows = sig.green_windows(0.0, 1000.0)
        for t in np.arange(0.0, 1000.0, 0.25):
            t = float(t)
            state = sig.state_at(t)
            assert state == sig.state_at(t + 3 * sig.cycle_s)
            dt = sig.time_to_switch_s(t)
            assert 0 < dt <= max(sig.green_s, sig.yellow_s, sig.red_s)
            assert sig.state_at(t + dt - 1e-6) == state
            assert sig.state_at(t + dt + 1e-6) != state
            in_window = any(a <= t < b for a, b in windows)
            assert in_window == (state == "G")
            g = sig.next_green_start_s(t)
            assert t <= g < t + sig.cycle_s
            assert sig.state_at(g + 1e-6) == "G" and sig.state_at(g - 1e-6) != "G"


def test_arlington_route_from_scenario() -> None:
    r = Route.from_scenario(load_scenario("arlington"))
    assert r.length_m == pytest.approx(6873.0)
    assert [s.id for s in r.signals] == ["tl1", "tl2", "tl3", "tl4", "tl5"]
    assert [s.id for s in r.stop_signs] == ["stop1"]
    assert [x.id for x in r.intersections()] == ["tl1", "tl2", "stop1", "tl3", "tl4", "tl5"]
    assert float(r.elevation_m(0.0)) == 240.0 and float(r.elevation_m(6873.0)) == 241.0
    assert float(r.elevation_m(1700.0)) == pytest.approx(275.0)
    assert float(r.grade_rad(1500.0)) == pytest.approx(math.atan(0.04))
    assert float(r.speed_limit_mps(3100.0)) == pytest.approx(25 * MPH)  # the STOP sign's school zone
    assert np.max(np.abs(r.segment_grade_rad)) <= math.atan(0.041)


def _next_limit_by_scan(route: Route, s_m: float) -> tuple[float, float] | None:
    """The definition: the first later segment whose limit differs from the one at ``s_m``."""
    i = int(route.segment_index(s_m))
    here = route.segment_speed_limit_mps[i]
    for k in range(i + 1, len(route.segment_speed_limit_mps)):
        if route.segment_speed_limit_mps[k] != here:
            return float(route.segment_start_m[k]), float(route.segment_speed_limit_mps[k])
    return None


def _first_at_or_ahead(items: tuple, s_m: float) -> object | None:  # type: ignore[type-arg]
    return next((x for x in items if x.position_m >= s_m), None)


def test_fast_lookups_agree_with_their_definitions_along_arlington() -> None:
    """``next_speed_limit``, ``next_signal`` and ``next_stop_sign`` (tables and bisection) against plain scans,
    every 0.7 m along the built-in route, exactly at every boundary and stop line, and beyond both ends."""
    route = Route.from_scenario(load_scenario("arlington"))
    points = list(np.arange(-5.0, route.length_m + 5.0, 0.7))
    points += [float(x) for x in route.segment_start_m] + [float(x) for x in route.segment_end_m]
    points += [x.position_m + d for x in (*route.signals, *route.stop_signs) for d in (-1e-9, 0.0, 1e-9)]
    for s in points:
        assert route.next_speed_limit(s) == _next_limit_by_scan(route, s), s
        assert route.next_signal(s) is _first_at_or_ahead(route.signals, s), s
        assert route.next_stop_sign(s) is _first_at_or_ahead(route.stop_signs, s), s
    assert route.next_signal(math.nan) is None and route.next_stop_sign(math.nan) is None
