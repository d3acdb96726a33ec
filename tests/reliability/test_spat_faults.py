"""SPaT faults: missing, stale and lying SPaT. The messages the faults produce; when the controller stops trusting
SPaT; and in closed loop (kinematic backend) the ego never enters on red, stops on the line and still finishes,
while the no-fault run is unchanged."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ecodrive.cases import get_case
from ecodrive.control.signal_trust import SignalTrust, SignalTrustParams, spat_predicted_states
from ecodrive.control.types import Observation, PerceivedSignal, SignalAhead, SignalProgram, SpatMessage
from ecodrive.route import Route
from ecodrive.scenario import Scenario, load_scenario, scenario_from_dict
from ecodrive.sim.backend import SignalView
from ecodrive.sim.runner import RunResult, run_case
from ecodrive.sim.v2x import SpatFaults, spat_from_views

PROGRAM = SignalProgram(cycle_s=60.0, green_s=30.0, yellow_s=4.0, offset_s=0.0)
"""Green 0-30 s, yellow 30-34 s, red 34-60 s of each minute."""
ARLINGTON = load_scenario("arlington")


def _view(t_s: float, distance_m: float = 150.0) -> SignalView:
    state, end_s = PROGRAM.state_at(t_s)
    return SignalView("tl", distance_m, state, end_s, PROGRAM)


def _obs(
    t_s: float, spat: tuple[SpatMessage, ...], distance_m: float = 150.0, seen: str | None = None
) -> Observation:
    return Observation(
        t_s=t_s,
        s_m=1000.0 - distance_m,
        speed_mps=10.0,
        accel_mps2=0.0,
        lane_index=0,
        n_lanes=1,
        speed_limit_mps=15.0,
        spat=spat,
        next_signal=SignalAhead("tl", distance_m),
        perceived_signal=None if seen is None else PerceivedSignal("tl", seen, distance_m),  # type: ignore[arg-type]
    )


def _trust() -> SignalTrust:
    return SignalTrust(SignalTrustParams(), spat_range_m=300.0, control_period_s=0.1)


# ---- the faulty messages ---------------------------------------------------------------------------------
def test_a_shifted_broadcaster_lies_consistently() -> None:
    """Timing 10 s ahead: at t = 22 s (green, 8 s left) it says yellow ending at 24 s, and its program, state
    and end time agree with one another, so nothing but the real light shows the lie."""
    (msg,) = spat_from_views([_view(22.0)], 22.0, 300.0, faults=SpatFaults(time_shift_s=10.0))
    assert _view(22.0).state == "G"
    assert msg.state == "Y" and msg.min_end_time_s == pytest.approx(24.0)
    assert msg.program is not None and msg.program.offset_s == pytest.approx(50.0)
    assert msg.program.state_at(22.0) == ("Y", pytest.approx(24.0))
    assert msg.timestamp_s == 22.0  # fresh


def test_wrong_states_replace_the_state_only_and_are_seeded() -> None:
    faults = SpatFaults(wrong_state_probability=1.0)
    rng = np.random.default_rng(3)
    msgs = [spat_from_views([_view(10.0)], 10.0, 300.0, faults=faults, rng=rng)[0] for _ in range(20)]
    assert {m.state for m in msgs} == {"Y", "R"}  # never the true green, both wrong states drawn
    assert all(m.min_end_time_s == 30.0 and m.program == PROGRAM for m in msgs)
    with pytest.raises(ValueError, match="rng"):
        spat_from_views([_view(10.0)], 10.0, 300.0, faults=faults)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    half = SpatFaults(wrong_state_probability=0.5)
    a = [
        spat_from_views([_view(t)], t, 300.0, faults=half, rng=rng_a)[0].state for t in np.arange(0, 30, 0.1)
    ]
    b = [
        spat_from_views([_view(t)], t, 300.0, faults=half, rng=rng_b)[0].state for t in np.arange(0, 30, 0.1)
    ]
    assert a == b and 0.3 < sum(s != "G" for s in a) / len(a) < 0.7


@pytest.mark.parametrize(
    "kwargs",
    [{"wrong_state_probability": -0.1}, {"wrong_state_probability": 1.5}, {"time_shift_s": math.nan}],
)
def test_invalid_faults_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        SpatFaults(**kwargs)


# ---- when SPaT is trusted -----------------------------------------------------------------------------
def test_fresh_consistent_spat_leaves_the_observation_untouched() -> None:
    trust = _trust()
    for t in np.arange(20.0, 40.0, 0.1):
        obs = _obs(float(t), spat_from_views([_view(float(t))], float(t), 300.0), seen=_view(float(t)).state)
        out, status = trust.assess(obs)
        assert out is obs and status is not None and status.trusted


def test_missing_spat_is_bridged_briefly_then_distrusted() -> None:
    trust = _trust()
    first = spat_from_views([_view(10.0)], 10.0, 300.0)
    trust.assess(_obs(10.0, first))
    out, status = trust.assess(_obs(10.8, (), distance_m=142.0))
    assert status is not None and status.trusted
    assert out.spat[0].signal_id == "tl" and out.spat[0].distance_m == pytest.approx(142.0)
    out, status = trust.assess(_obs(11.2, (), distance_m=138.0))
    assert status is not None and not status.trusted and "old" in status.reason
    # without the camera the modes see a red of unknown end
    assert out.spat[0].state == "R" and out.spat[0].min_end_time_s == math.inf
    # never received at all, within V2I range: not trusted; far beyond it: nothing expected
    assert not _trust().assess(_obs(10.0, (), distance_m=200.0))[1].trusted  # type: ignore[union-attr]
    assert _trust().assess(_obs(10.0, (), distance_m=290.0))[1] is None


def test_a_contradiction_with_the_camera_distrusts_the_signal_for_good() -> None:
    trust = _trust()
    lying = spat_from_views([_view(20.0)], 20.0, 300.0, faults=SpatFaults(time_shift_s=12.0))
    assert lying[0].state == "Y"
    out, status = trust.assess(_obs(20.0, lying, seen="G"))
    assert status is not None and not status.trusted and "camera sees G" in status.reason
    # the camera's green is what the modes see, with an end that may come at any moment
    assert out.spat[0].state == "G" and out.spat[0].min_end_time_s == 20.0 and out.spat[0].program is None
    honest = spat_from_views([_view(21.0)], 21.0, 300.0)
    _, status = trust.assess(_obs(21.0, honest, seen="G"))
    assert status is not None and not status.trusted


def test_a_message_against_its_own_program_is_distrusted() -> None:
    msg = replace(spat_from_views([_view(10.0)], 10.0, 300.0)[0], state="R")
    _, status = _trust().assess(_obs(10.0, (msg,)))
    assert status is not None and not status.trusted and "own program" in status.reason


def test_a_switch_seen_within_the_tolerance_is_no_contradiction() -> None:
    msg = spat_from_views([_view(29.9)], 29.9, 300.0)[0]
    assert spat_predicted_states(msg, 29.9, 0.2) == {"G", "Y"}
    _, status = _trust().assess(_obs(29.9, (msg,), seen="Y"))
    assert status is not None and status.trusted


# ---- closed loop ---------------------------------------------------------------------------------------
def _stops_at_signals(result: RunResult, route: Route) -> list[float]:
    """Distance to the line of every standstill within 10 m before a signal [m]."""
    df = result.trace.to_pandas()
    out = []
    for sig in route.signals:
        d = sig.position_m - df["s_m"].to_numpy()
        stopped = (df["v_mps"].to_numpy() < 0.1) & (d >= -1.0) & (d < 10.0)
        out.extend(d[stopped].tolist())
    return out


def _run(scenario: Scenario, faults: SpatFaults | None, **kw: float) -> RunResult:
    return run_case(scenario, get_case("v2i"), backend="kinematic", spat_faults=faults, **kw)  # type: ignore[arg-type]


def test_without_faults_the_v2i_run_is_unchanged() -> None:
    s = _run(ARLINGTON, None).summary
    assert s["fuel_g"] == pytest.approx(325.5, abs=0.05)
    assert s["stops"] == 1 and s["red_light_violations"] == 0
    assert s["spat_untrusted_time_s"] == 0.0


@pytest.mark.parametrize(
    "faults",
    [
        SpatFaults(loss_probability=1.0),
        SpatFaults(loss_probability=0.9),
        SpatFaults(staleness_s=2.0),
        SpatFaults(wrong_state_probability=0.1),
        SpatFaults(wrong_state_probability=1.0),
        SpatFaults(time_shift_s=2.0),
        SpatFaults(time_shift_s=10.0),
        SpatFaults(time_shift_s=-30.0),
    ],
    ids=["loss-100", "loss-90", "stale-2", "wrong-10", "wrong-100", "shift+2", "shift+10", "shift-30"],
)
def test_faulty_spat_never_leads_into_a_red_and_the_ego_stops_on_the_line(faults: SpatFaults) -> None:
    route = Route.from_scenario(ARLINGTON)
    result = _run(ARLINGTON, faults)
    s = result.summary
    assert s["red_light_violations"] == 0, s["red_light_violation_events"]
    assert s["distance_m"] == pytest.approx(route.length_m - 5.0, abs=2.0)  # finished the route
    assert s["spat_untrusted_time_s"] > 0.0  # the fault was noticed
    assert s["min_accel_mps2"] >= -8.0 - 1e-9
    for d in _stops_at_signals(result, route):
        assert 0.0 <= d <= 0.5, f"stopped {d:.2f} m before a line"


def test_no_spat_at_all_never_passes_at_green_on_spat_and_waits_for_the_camera() -> None:
    result = _run(ARLINGTON, SpatFaults(loss_probability=1.0))
    modes = result.summary["mode_time_s"]
    assert "pass-at-green" not in modes
    assert modes.get("cautious-approach", 0.0) > 0.0
    assert result.summary["stops"] >= 1
    # every departure from a signal's line happened on green
    df = result.trace.to_pandas()
    moving_off = (df["v_mps"].shift(1) < 0.1) & (df["v_mps"] >= 0.1) & (df["signal_distance_m"] < 1.0)
    assert set(df.loc[moving_off, "signal_state"]) <= {"G"}


def _one_light(offset_s: float, mph: float) -> Scenario:
    position_m = 10.0 * mph
    return scenario_from_dict(
        {
            "name": "one-light",
            "route": {
                "lanes_per_direction": 1,
                "segments": [{"length_m": position_m + 250.0, "speed_limit_mph": mph}],
                "signals": [
                    {"id": "tl", "position_m": position_m, "cycle_s": 60.0, "green_s": 30.0, "yellow_s": 4.0}
                    | {"offset_s": offset_s}
                ],
            },
        }
    )


@pytest.mark.parametrize("mph", [45.0, 25.0])
@pytest.mark.parametrize(
    "faults",
    [SpatFaults(loss_probability=1.0), SpatFaults(time_shift_s=3.0), SpatFaults(time_shift_s=-15.0)],
    ids=["loss-100", "shift+3", "shift-15"],
)
def test_every_arrival_phase_at_one_light_is_safe(faults: SpatFaults, mph: float) -> None:
    """The light's phase at the ego's arrival swept over the cycle (every 4 s): yellows met at every distance
    included, without SPaT or with a lying one."""
    for offset_s in np.arange(0.0, 60.0, 4.0):
        s = _run(_one_light(float(offset_s), mph), faults).summary
        assert s["red_light_violations"] == 0, (offset_s, s["red_light_violation_events"])
        assert s["min_accel_mps2"] >= -8.0 - 1e-9


def test_a_short_camera_range_only_slows_the_fallback_down() -> None:
    far = _run(ARLINGTON, SpatFaults(loss_probability=1.0)).summary
    near = _run(ARLINGTON, SpatFaults(loss_probability=1.0), camera_range_m=30.0).summary
    assert near["red_light_violations"] == 0
    assert near["travel_time_s"] >= far["travel_time_s"] - 1.0
