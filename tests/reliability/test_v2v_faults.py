"""V2V faults: loss 0/50/100 % and latency 0/0.3/1.0 s. CACC and Eco-CACC treat an old acceleration as missing,
and the closed loop never collides behind a lead that brakes at -8 m/s^2, even right after accelerating (the
worst case for a stale feed-forward)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ecodrive.control.modes.cacc import CaccMode, CaccParams
from ecodrive.control.modes.eco_cacc import EcoCaccMode
from ecodrive.control.types import LeadVehicle, Mode
from ecodrive.sim.backend import OtherVehicle
from ecodrive.sim.v2x import V2VChannel, V2VChannelParams, V2VMessage, lead_from_view
from tests.v2v.harness import CONTROLLER, EGO_SPEED_MPS, VEHICLE, Controlled, Scripted, observation, simulate

MODES = {
    "cacc": lambda: CaccMode(CONTROLLER, VEHICLE),
    "eco-cacc": lambda: EcoCaccMode(CONTROLLER, VEHICLE),
}
LATENCIES_S = (0.0, 0.3, 1.0)
LOSSES = (0.0, 0.5, 1.0)


def _channel(latency_s: float, loss: float) -> V2VChannelParams:
    """A channel whose timeout lets even the 1 s old messages through, so that the mode itself must drop them."""
    return V2VChannelParams(latency_s=latency_s, loss_probability=loss, timeout_s=2.0)


def test_a_one_second_old_message_reaches_the_controller_with_its_age() -> None:
    chan = V2VChannel(_channel(1.0, 0.0))
    for k in range(21):
        chan.send(V2VMessage("lead", 0.1 * k, 20.0, 1.5))
    lead = lead_from_view(OtherVehicle("lead", 30.0, 20.0, -8.0, True), chan.receive("lead", 2.0), 2.0)
    assert lead.accel_mps2 == 1.5 and lead.v2v_age_s == pytest.approx(1.0)


@pytest.mark.parametrize("mode_name", list(MODES))
def test_an_acceleration_older_than_the_limit_counts_as_missing(mode_name: str) -> None:
    """The same gentle approach with a stale +1.5 m/s^2 (1 s old) and with no V2V at all gives the same
    commands; a fresh one changes them (the approach is gentle so that no command saturates at the comfort
    deceleration, where a lead's acceleration could not change it)."""
    assert CaccParams().max_v2v_age_s < 1.0

    def commands(accel: float | None, age_s: float) -> list[float]:
        mode = MODES[mode_name]()
        out = []
        for k in range(60):
            t, gap = 0.1 * k, 25.0 - 0.05 * k
            lead = LeadVehicle("lead", gap, 19.5, accel, age_s)
            out.append(mode.decide(observation(20.0, lead, t_s=t)).accel_mps2)
        return out

    stale, missing, fresh = commands(1.5, 1.0), commands(None, 0.0), commands(1.5, 0.1)
    assert stale == missing
    assert fresh != missing


def _accelerate_then_brake(gap_m: float) -> list[Scripted]:
    """The lead accelerates at 1.5 m/s^2 for 2 s, then brakes at -8 m/s^2 to a stop: a delayed message still
    reports the acceleration while it already brakes."""
    return [
        Scripted(
            "lead",
            lambda t: 1.5 if 3.0 <= t < 5.0 else (-8.0 if t >= 5.0 else 0.0),
            EGO_SPEED_MPS,
            s_m=gap_m + VEHICLE.length_m,
        )
    ]


def _emergency_brake(gap_m: float) -> list[Scripted]:
    """The lead brakes at -8 m/s^2 from 20 m/s to a stop at t = 5 s."""
    return [
        Scripted("lead", lambda t: -8.0 if t >= 5.0 else 0.0, EGO_SPEED_MPS, s_m=gap_m + VEHICLE.length_m)
    ]


@pytest.mark.parametrize(
    "behaviour", [_accelerate_then_brake, _emergency_brake], ids=["accel-brake", "brake"]
)
@pytest.mark.parametrize("mode_name", list(MODES))
def test_no_collision_over_the_v2v_fault_grid(mode_name: str, behaviour: object) -> None:
    for latency_s, loss in itertools.product(LATENCIES_S, LOSSES):
        mode: Mode = MODES[mode_name]()
        gap0 = mode.desired_gap_m(EGO_SPEED_MPS)  # type: ignore[attr-defined]
        run = simulate(
            behaviour(gap0),  # type: ignore[operator]
            [Controlled("ego", mode, EGO_SPEED_MPS, 0.0)],
            25.0,
            _channel(latency_s, loss),
            seed=7,
        )
        ego = run["ego"]
        where = f"latency {latency_s} s, loss {loss:.0%}"
        assert ego.min_gap_m >= 1.99, f"{where}: gap {ego.min_gap_m:.2f} m"
        assert ego.speed_mps[-1] == 0.0, f"{where}: did not stop behind the lead"
        assert np.nanmin(ego.accel_mps2) >= -VEHICLE.max_brake_decel_mps2 - 1e-9
