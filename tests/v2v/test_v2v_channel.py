"""The V2V channel (latency, loss, timeout) and SPaT construction."""

from __future__ import annotations

import numpy as np
import pytest

from ecodrive.control.types import SignalProgram
from ecodrive.sim.backend import OtherVehicle, SignalView
from ecodrive.sim.v2x import (
    SpatFaults,
    V2VChannel,
    V2VChannelParams,
    V2VMessage,
    lead_from_view,
    program_state,
    spat_from_views,
)

DT = 0.1


def _broadcast(chan: V2VChannel, n: int, sender: str = "lead") -> list[V2VMessage | None]:
    """Send one message per step (accel = step index) and read back at the same step."""
    got = []
    for k in range(n):
        t = k * DT
        chan.send(V2VMessage(sender, t, 20.0, float(k)))
        got.append(chan.receive(sender, t))
    return got


def test_default_latency_delivers_the_previous_steps_message() -> None:
    got = _broadcast(V2VChannel(), 20)
    assert got[0] is None  # nothing has arrived yet at t = 0
    for k in range(1, 20):
        msg = got[k]
        assert msg is not None
        assert msg.accel_mps2 == k - 1  # exactly one 0.1 s step old
        assert k * DT - msg.t_s == pytest.approx(0.1)


def test_longer_latency_delivers_newest_elapsed_message() -> None:
    got = _broadcast(V2VChannel(V2VChannelParams(latency_s=0.35)), 20)
    assert all(m is None for m in got[:4])
    for k in range(4, 20):
        msg = got[k]
        assert msg is not None and msg.accel_mps2 == k - 4  # newest with t + 0.35 <= now


def test_messages_older_than_timeout_count_as_lost() -> None:
    chan = V2VChannel(V2VChannelParams(latency_s=0.1, timeout_s=0.5))
    chan.send(V2VMessage("lead", 0.0, 20.0, 1.0))
    assert chan.receive("lead", 0.3) is not None
    assert chan.receive("lead", 0.5) is not None
    assert chan.receive("lead", 0.61) is None


def test_full_loss_delivers_nothing_and_counts() -> None:
    chan = V2VChannel(V2VChannelParams(loss_probability=1.0))
    assert all(m is None for m in _broadcast(chan, 50))
    assert chan.lost_count == chan.sent_count == 50


def test_partial_loss_is_reproducible_with_a_seed_and_near_its_rate() -> None:
    params = V2VChannelParams(loss_probability=0.3)
    a, b, c = V2VChannel(params, seed=7), V2VChannel(params, seed=7), V2VChannel(params, seed=8)
    ra, rb, rc = _broadcast(a, 2000), _broadcast(b, 2000), _broadcast(c, 2000)
    assert ra == rb
    assert ra != rc
    assert 0.25 < a.lost_count / a.sent_count < 0.35
    # With 30 % loss the link almost never goes silent for the 0.5 s timeout: the receiver mostly has a
    # message.
    assert sum(m is not None for m in ra) > 1900


def test_reset_restarts_the_draws() -> None:
    chan = V2VChannel(V2VChannelParams(loss_probability=0.5), seed=3)
    first = _broadcast(chan, 100)
    chan.reset()
    assert _broadcast(chan, 100) == first


def test_senders_are_kept_apart() -> None:
    chan = V2VChannel()
    chan.send(V2VMessage("a", 0.0, 10.0, 1.0))
    chan.send(V2VMessage("b", 0.0, 12.0, -1.0))
    a, b = chan.receive("a", 0.1), chan.receive("b", 0.1)
    assert a is not None and a.speed_mps == 10.0
    assert b is not None and b.speed_mps == 12.0
    assert chan.receive("c", 0.1) is None


def test_invalid_channel_params_are_refused() -> None:
    with pytest.raises(ValueError, match="loss_probability"):
        V2VChannelParams(loss_probability=1.5)
    with pytest.raises(ValueError, match="latency_s"):
        V2VChannelParams(latency_s=-0.1)


def test_lead_from_view_uses_v2v_only_when_equipped_and_matching() -> None:
    view = OtherVehicle("car1", gap_m=25.0, speed_mps=15.0, accel_mps2=-1.0, v2v=True)
    msg = V2VMessage("car1", 9.9, 15.1, -0.8)
    lead = lead_from_view(view, msg, 10.0)
    assert (lead.gap_m, lead.speed_mps, lead.accel_mps2) == (25.0, 15.0, -0.8)
    assert lead.v2v_age_s == pytest.approx(0.1)
    assert lead_from_view(view, None, 10.0).accel_mps2 is None
    assert lead_from_view(view, V2VMessage("other", 9.9, 1.0, 1.0), 10.0).accel_mps2 is None
    unequipped = OtherVehicle("car1", 25.0, 15.0, -1.0, v2v=False)
    assert lead_from_view(unequipped, msg, 10.0).accel_mps2 is None


PROGRAM = SignalProgram(cycle_s=60.0, green_s=30.0, yellow_s=4.0, offset_s=0.0)


def _views() -> list[SignalView]:
    return [
        SignalView("far", 450.0, "G", 30.0, PROGRAM),
        SignalView("mid", 200.0, "R", 60.0, PROGRAM),
        SignalView("near", 80.0, "Y", 34.0, PROGRAM),
    ]


def test_spat_keeps_signals_in_range_nearest_first_with_next_switch() -> None:
    msgs = spat_from_views(_views(), 31.0, 300.0)
    assert [m.signal_id for m in msgs] == ["near", "mid"]
    near = msgs[0]
    assert (near.state, near.min_end_time_s, near.likely_end_time_s) == ("Y", 34.0, 34.0)
    assert near.distance_m == 80.0 and near.timestamp_s == 31.0 and near.program == PROGRAM
    assert spat_from_views(_views(), 31.0, 50.0) == ()


def test_program_state_matches_fixed_time_program() -> None:
    assert program_state(PROGRAM, 10.0) == ("G", 30.0)
    assert program_state(PROGRAM, 31.0) == ("Y", 34.0)
    assert program_state(PROGRAM, 59.0) == ("R", 60.0)
    assert program_state(PROGRAM, 61.0) == ("G", 90.0)


def test_stale_spat_describes_the_past_state() -> None:
    # At t = 31 s the signal is yellow; a message 2 s old still says green, ending at 30 s.
    msgs = spat_from_views(_views(), 31.0, 300.0, faults=SpatFaults(staleness_s=2.0))
    near = msgs[0]
    assert near.timestamp_s == pytest.approx(29.0)
    assert (near.state, near.min_end_time_s) == ("G", 30.0)


def test_spat_loss_is_seeded_and_needs_a_generator() -> None:
    faults = SpatFaults(loss_probability=0.5)
    with pytest.raises(ValueError, match="rng"):
        spat_from_views(_views(), 31.0, 300.0, faults=faults)
    runs = []
    for seed in (1, 1):
        rng = np.random.default_rng(seed)
        runs.append([len(spat_from_views(_views(), 31.0, 300.0, faults=faults, rng=rng)) for _ in range(200)])
    assert runs[0] == runs[1]
    assert 150 < sum(runs[0]) < 250  # two signals in range, each kept half of the time
    assert spat_from_views(_views(), 31.0, 300.0, faults=SpatFaults(loss_probability=1.0), rng=rng) == ()
