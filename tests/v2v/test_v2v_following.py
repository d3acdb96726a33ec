"""ACC, CACC and Eco-CACC in the closed loop: no collision over the lead-behaviour catalogue, Eco-CACC absorbs
an erratic lead, a CACC platoon is string stable, and CACC falls back to ACC when V2V is lost."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest

from ecodrive.control.modes.acc import AccMode
from ecodrive.control.modes.cacc import CaccMode
from ecodrive.control.modes.eco_cacc import EcoCaccMode, LowPassFilter
from ecodrive.control.types import LeadVehicle, Mode
from ecodrive.sim.v2x import V2VChannelParams

from .harness import (
    CATALOGUE,
    CONTROLLER,
    EGO_SPEED_MPS,
    VEHICLE,
    Controlled,
    Scripted,
    follow,
    observation,
    platoon,
    simulate,
)

MODES: dict[str, Callable[[], Mode]] = {
    "acc": lambda: AccMode(CONTROLLER, VEHICLE),
    "cacc": lambda: CaccMode(CONTROLLER, VEHICLE),
    "eco_cacc": lambda: EcoCaccMode(CONTROLLER, VEHICLE),
}


@pytest.mark.parametrize("behaviour", list(CATALOGUE))
@pytest.mark.parametrize("mode_name", list(MODES))
def test_no_collision_over_the_catalogue(mode_name: str, behaviour: str) -> None:
    run = follow(MODES[mode_name](), behaviour, t_end_s=100.0 if behaviour == "stop_and_go" else 60.0)
    ego = run["ego"]
    assert ego.min_gap_m > 0.0
    # The safety layer's standstill margin is kept (to rounding) even behind a lead braking at -8 m/s^2.
    assert ego.min_gap_m >= 1.99
    assert np.nanmin(ego.speed_mps) >= 0.0


@pytest.mark.parametrize("mode_name", list(MODES))
def test_emergency_brake_needs_the_safety_layer_and_stops_behind(mode_name: str) -> None:
    run = follow(MODES[mode_name](), "emergency_brake", t_end_s=30.0)
    ego = run["ego"]
    assert ego.overridden.any()
    assert set(c for c in ego.causes if c) == {"gap_below_safe_distance"}
    assert ego.speed_mps[-1] == 0.0
    assert 1.99 <= ego.gap_m[-1] <= 5.0  # stopped just behind the lead, not far back


@pytest.mark.parametrize("mode_name", list(MODES))
@pytest.mark.parametrize("behaviour", ["steady", "sinusoid", "stop_and_go"])
def test_safety_layer_stays_out_of_ordinary_following(mode_name: str, behaviour: str) -> None:
    run = follow(MODES[mode_name](), behaviour, t_end_s=100.0 if behaviour == "stop_and_go" else 60.0)
    ego = run["ego"]
    assert not ego.overridden.any()
    # The modes keep to the comfort limits on their own.
    assert np.nanmin(ego.accel_mps2) >= -CONTROLLER.comfort_decel_mps2 - 1e-9
    assert np.nanmax(ego.accel_mps2) <= CONTROLLER.comfort_accel_mps2 + 1e-9


@pytest.mark.parametrize("mode_name", list(MODES))
def test_steady_following_holds_speed_and_gap(mode_name: str) -> None:
    mode = MODES[mode_name]()
    run = follow(mode, "steady", t_end_s=30.0)
    ego = run["ego"]
    assert np.nanmax(np.abs(ego.accel_mps2)) < 1e-6
    assert ego.gap_m[-1] == pytest.approx(mode.desired_gap_m(EGO_SPEED_MPS), abs=0.01)  # type: ignore[attr-defined]


def test_eco_cacc_absorbs_an_erratic_lead_better_than_cacc() -> None:
    cacc = follow(MODES["cacc"](), "sinusoid", t_end_s=60.0)["ego"]
    eco = follow(MODES["eco_cacc"](), "sinusoid", t_end_s=60.0)["ego"]
    # Same trip (the comparison is fair): both follow the same lead for 60 s.
    assert eco.distance_m == pytest.approx(cacc.distance_m, rel=0.01)
    assert eco.accel_rms_mps2() < 0.6 * cacc.accel_rms_mps2()
    assert eco.fuel_g() < 0.8 * cacc.fuel_g()


def test_eco_cacc_copies_the_perturbation_less_than_it_receives() -> None:
    run = follow(MODES["eco_cacc"](), "sinusoid", t_end_s=60.0)
    lead_swing = np.ptp(run["lead"].speed_mps[100:])
    ego_swing = np.ptp(run["ego"].speed_mps[100:])
    assert ego_swing < 0.5 * lead_swing


def test_eco_cacc_rides_through_an_erratic_lead_inside_its_corridor() -> None:
    """Behind the +-1.5 m/s sinusoid lead (+-1.9 m/s^2) the gap never leaves the corridor, the ego's
    acceleration stays gentle, and it spends less fuel than ACC (which regulates a single gap) on the same trip."""
    mode = EcoCaccMode(CONTROLLER, VEHICLE)
    run = follow(mode, "sinusoid", t_end_s=60.0)
    ego = run["ego"]
    gaps = ego.gap_m[~np.isnan(ego.gap_m)]
    assert gaps.min() > mode.near_gap_m(EGO_SPEED_MPS + 1.5)
    assert gaps.max() < mode.far_gap_m(EGO_SPEED_MPS - 1.5)
    lead_peak = float(np.nanmax(np.abs(run["lead"].accel_mps2)))
    assert ego.accel_rms_mps2() < 0.2
    assert np.nanmax(np.abs(ego.accel_mps2)) < 0.35 * lead_peak
    acc = follow(MODES["acc"](), "sinusoid", t_end_s=60.0)["ego"]
    assert ego.distance_m == pytest.approx(acc.distance_m, rel=0.01)
    assert ego.fuel_g() < 0.8 * acc.fuel_g()


def test_eco_cacc_answers_a_sustained_braking_from_the_corridor_middle() -> None:
    """A lead braking at 2 m/s^2 to a stop, the ego starting in the corridor's middle: the ego brakes within
    1.5 s of the lead and stops behind it without the safety layer."""
    mode = EcoCaccMode(CONTROLLER, VEHICLE)
    run = follow(mode, "stop_and_go", t_end_s=25.0)
    ego = run["ego"]
    assert ego.gap_m[0] == pytest.approx(mode.desired_gap_m(EGO_SPEED_MPS), abs=0.01)
    braking = ego.accel_mps2 < -0.5
    assert braking.any()
    t_brake = 0.1 * int(np.argmax(braking))
    assert 5.0 <= t_brake < 5.0 + 1.5  # the lead starts braking at t = 5 s
    assert not ego.overridden.any()
    assert ego.min_gap_m > 2.5


def test_eco_cacc_does_not_start_its_filter_from_a_stale_message() -> None:
    """A new lead whose last V2V message is 2 s old: its acceleration then says nothing of now, and the filter
    starts from 0; a fresh one starts it at the lead's acceleration."""
    stale, fresh = EcoCaccMode(CONTROLLER, VEHICLE), EcoCaccMode(CONTROLLER, VEHICLE)
    stale.decide(observation(20.0, LeadVehicle("a", 30.0, 20.0, 3.0, 2.0)))
    fresh.decide(observation(20.0, LeadVehicle("a", 30.0, 20.0, 3.0, 0.1)))
    assert stale.filtered_lead_accel_mps2 == pytest.approx(0.0, abs=1e-12)
    assert fresh.filtered_lead_accel_mps2 == pytest.approx(3.0)


@pytest.mark.parametrize("mode_name", ["cacc", "eco_cacc"])
def test_following_again_behind_the_same_lead_starts_afresh(mode_name: str) -> None:
    """Car following ends (the mode is not called for 30 s) and begins again behind the same lead, now stopped:
    slowed down meanwhile: the command is that of a mode that never saw the lead (no stale filter state)."""
    from ecodrive.control.modes.cacc import CaccParams

    params = CaccParams(feedforward_lag_s=0.9, feedforward_gain=1.0)
    make = {
        "cacc": lambda: CaccMode(CONTROLLER, VEHICLE, params),
        "eco_cacc": lambda: EcoCaccMode(CONTROLLER, VEHICLE),
    }[mode_name]
    seen, fresh = make(), make()
    for k in range(30):
        seen.decide(observation(20.0, LeadVehicle("a", 30.0, 20.0, -3.0, 0.1), t_s=0.1 * k))
    # a situation where the stale state would change the command (not saturated, not cruise-limited)
    later_lead = {
        "cacc": LeadVehicle("a", 9.5, 5.0, 0.0, 0.1),
        "eco_cacc": LeadVehicle("a", 30.0, 0.0, 0.0, 0.1),
    }
    later = observation(6.0, later_lead[mode_name], t_s=33.0)
    assert seen.decide(later).accel_mps2 == pytest.approx(fresh.decide(later).accel_mps2, abs=1e-9)


def test_eco_cacc_answers_a_braking_beyond_comfort_within_a_second() -> None:
    """A lead braking at -3 m/s^2 (beyond the 2 m/s^2 comfort limit) from the corridor's near edge: Eco-CACC
    brakes at its comfort limit within 0.8 s (the preview of the filtered deceleration; CACC takes 0.2 s), and
    the safety layer ends the stop without contact."""
    mode = EcoCaccMode(CONTROLLER, VEHICLE)
    gap = mode.near_gap_m(EGO_SPEED_MPS)
    lead = [Scripted("lead", lambda t: -3.0 if t >= 5.0 else 0.0, EGO_SPEED_MPS, s_m=gap + VEHICLE.length_m)]
    ego = simulate(lead, [Controlled("ego", mode, EGO_SPEED_MPS, 0.0)], 20.0, None, 0)["ego"]
    full = ego.accel_mps2 <= -CONTROLLER.comfort_decel_mps2 + 1e-9
    assert full.any()
    assert 5.0 <= 0.1 * int(np.argmax(full)) <= 5.8
    assert ego.min_gap_m > 1.9
    assert float(np.nanmin(ego.accel_mps2)) >= -VEHICLE.max_brake_decel_mps2 - 1e-9


def test_eco_cacc_corridor_must_not_be_empty() -> None:
    from ecodrive.control.modes.cacc import CaccParams
    from ecodrive.control.modes.eco_cacc import EcoCaccParams

    with pytest.raises(ValueError, match="corridor"):
        EcoCaccParams(cacc=CaccParams(time_gap_s=2.0), far_time_gap_s=1.5)


def test_cacc_feedforward_lag_filters_the_v2v_acceleration_with_its_time_constant() -> None:
    """With ``feedforward_lag_s`` = h the fed-forward acceleration follows a step of the lead's acceleration
    with time constant h (the 1 / (1 + h s) of Naus et al.); with the default 0 it is the raw value at once."""
    from ecodrive.control.modes.cacc import CaccParams

    def feedforward(params: CaccParams) -> list[float]:
        with_a, without = CaccMode(CONTROLLER, VEHICLE, params), CaccMode(CONTROLLER, VEHICLE, params)
        out = []
        for k in range(40):
            t, a = 0.1 * k, (1.0 if k >= 10 else 0.0)
            gap = 21.0  # CACC's desired gap at 20 m/s: the feedback is the same in both
            rec = with_a.decide(observation(20.0, LeadVehicle("lead", gap, 20.0, a, 0.1), t_s=t))
            ref = without.decide(observation(20.0, LeadVehicle("lead", gap, 20.0, 0.0, 0.1), t_s=t))
            out.append((rec.accel_mps2 - ref.accel_mps2) / params.feedforward_gain)
        return out

    raw = feedforward(CaccParams())
    assert raw[10] == pytest.approx(1.0) and raw[9] == pytest.approx(0.0)
    lagged = feedforward(CaccParams(feedforward_lag_s=0.9, feedforward_gain=1.0))
    assert lagged[10] < 0.15  # one period after the step: dt / (h + dt) = 0.1
    assert lagged[19] == pytest.approx(1.0 - math.exp(-1.0), abs=0.04)  # after one time constant
    assert lagged[39] > 0.95


def test_low_pass_filter_gain_matches_butterworth() -> None:
    for order, expected in ((1, 1 / math.sqrt(1 + 2.0**2)), (2, 1 / math.sqrt(1 + 2.0**4))):
        f = LowPassFilter(0.1, 0.1, order)
        t = np.arange(0, 200, 0.1)
        y = np.array([f.update(math.sin(2 * math.pi * 0.2 * tk)) for tk in t])
        assert np.ptp(y[-500:]) / 2 == pytest.approx(expected, rel=0.03)
        f.reset(3.0)
        assert f.update(3.0) == pytest.approx(3.0)  # unit gain at DC, no start-up transient


def _perturbation(t: float) -> float:
    """Leader: -2 m/s^2 for 2 s, then +1 m/s^2 for 4 s (20 -> 16 -> 20 m/s) at t = 5 s."""
    if 5.0 <= t < 7.0:
        return -2.0
    if 7.0 <= t < 11.0:
        return 1.0
    return 0.0


def test_cacc_platoon_of_five_is_string_stable() -> None:
    run = platoon([CaccMode(CONTROLLER, VEHICLE) for _ in range(5)], _perturbation, t_end_s=60.0)
    peak_dv = [float(np.nanmax(np.abs(run[f"v{i}"].speed_mps - EGO_SPEED_MPS))) for i in range(6)]
    peak_a = [float(np.nanmax(np.abs(run[f"v{i}"].accel_mps2))) for i in range(6)]
    assert all(b < 0.95 * a for a, b in itertools.pairwise(peak_dv)), peak_dv
    assert all(b < a for a, b in itertools.pairwise(peak_a)), peak_a
    for i in range(1, 6):
        assert run[f"v{i}"].min_gap_m > 15.0
        assert not run[f"v{i}"].overridden.any()


def test_cacc_falls_back_to_acc_under_total_v2v_loss() -> None:
    mode = CaccMode(CONTROLLER, VEHICLE)
    acc_gap = AccMode(CONTROLLER, VEHICLE).desired_gap_m(EGO_SPEED_MPS)
    run = follow(mode, "steady", t_end_s=30.0, channel=V2VChannelParams(loss_probability=1.0))
    ego = run["ego"]
    assert mode.cooperation_weight == 0.0
    assert ego.gap_m[-1] == pytest.approx(acc_gap, abs=0.5)
    assert ego.reasons[-2] == "V2V lost: ACC fallback"
    assert not ego.overridden.any()


@pytest.mark.parametrize("behaviour", list(CATALOGUE))
@pytest.mark.parametrize("mode_name", ["cacc", "eco_cacc"])
def test_no_collision_without_v2v(mode_name: str, behaviour: str) -> None:
    run = follow(MODES[mode_name](), behaviour, t_end_s=60.0, channel=V2VChannelParams(loss_probability=1.0))
    assert run["ego"].min_gap_m >= 1.99


def test_v2v_outage_mid_run_widens_the_gap_smoothly() -> None:
    mode = CaccMode(CONTROLLER, VEHICLE)
    gap0 = mode.desired_gap_m(EGO_SPEED_MPS)
    lead = Scripted("lead", lambda t: 0.0, EGO_SPEED_MPS, s_m=gap0 + VEHICLE.length_m, v2v_until_s=10.0)
    run = simulate([lead], [Controlled("ego", mode, EGO_SPEED_MPS, 0.0)], 60.0)
    ego = run["ego"]
    before = ego.gap_m[: round(10.0 / 0.1)]
    assert np.allclose(before, gap0, atol=0.01)
    assert ego.gap_m[-1] == pytest.approx(AccMode(CONTROLLER, VEHICLE).desired_gap_m(EGO_SPEED_MPS), abs=0.5)
    assert np.nanmin(ego.accel_mps2) > -1.0  # a gentle drop back, far from the comfort limit
    assert not ego.overridden.any()


def test_cacc_rejoins_when_v2v_returns() -> None:
    mode = CaccMode(CONTROLLER, VEHICLE)
    for k in range(100):
        mode.decide(observation(lead=LeadVehicle("lead", 30.0, 20.0, None), t_s=k * 0.1))
    assert mode.cooperation_weight == 0.0
    for k in range(100, 200):
        mode.decide(observation(lead=LeadVehicle("lead", 30.0, 20.0, 0.0, 0.1), t_s=k * 0.1))
    assert mode.cooperation_weight == 1.0


def test_stale_v2v_acceleration_is_not_used() -> None:
    mode = CaccMode(CONTROLLER, VEHICLE)
    gap = mode.desired_gap_m(20.0)
    fresh = mode.decide(observation(lead=LeadVehicle("lead", gap, 20.0, -1.5, 0.1)))
    mode.reset()
    stale = mode.decide(observation(lead=LeadVehicle("lead", gap, 20.0, -1.5, 2.0)))
    assert fresh.accel_mps2 == pytest.approx(-1.5 * mode.params.feedforward_gain)
    assert stale.accel_mps2 == pytest.approx(0.0)


@pytest.mark.parametrize("mode_name", list(MODES))
def test_mode_conformance(mode_name: str) -> None:
    """Every car-following mode: inactive without a lead, finite output within comfort limits, resettable."""
    mode = MODES[mode_name]()
    free = mode.decide(observation(speed_mps=10.0))
    assert not free.applies and free.accel_mps2 > 0.0  # heads for the set speed
    rng = np.random.default_rng(0)
    for k in range(300):
        lead = LeadVehicle(
            "lead",
            gap_m=float(rng.uniform(0.5, 120.0)),
            speed_mps=float(rng.uniform(0.0, 30.0)),
            accel_mps2=None if rng.random() < 0.3 else float(rng.uniform(-8.0, 3.0)),
        )
        rec = mode.decide(observation(speed_mps=float(rng.uniform(0.0, 30.0)), lead=lead, t_s=0.1 * k))
        assert rec.applies and math.isfinite(rec.accel_mps2) and rec.speed_mps >= 0.0
        assert -CONTROLLER.comfort_decel_mps2 <= rec.accel_mps2 <= CONTROLLER.comfort_accel_mps2
    mode.reset()
    again = MODES[mode_name]()
    obs = observation(lead=LeadVehicle("x", 25.0, 18.0, -0.5))
    assert mode.decide(obs) == again.decide(obs)
