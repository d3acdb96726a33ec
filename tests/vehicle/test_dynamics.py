"""Road load, power, input limits and integration of the midsize-sedan model, checked against hand arithmetic.

Parameters of ``midsize_sedan``: m = 1600 kg, m_e = 1.05 x 1600 = 1680 kg, r0 = 0.009, rho = 1.204 kg/m^3,
A_f = 2.30 m^2, C_D = 0.30, g = 9.80665 m/s^2, eta_t = 0.90, P_max = 130 kW, P_acc = 800 W, F_max = 6500 N,
brake limit 8 m/s^2. Aerodynamic constant 0.5 x 1.204 x 2.30 x 0.30 = 0.41538 N s^2/m^2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ecodrive.vehicle import dynamics
from ecodrive.vehicle.params import PRESETS, VehicleParams, get_preset

VP = get_preset("midsize_sedan")
ROLL_N = 1600 * 9.80665 * 0.009  # = 141.21576 N on the flat
AERO_N_S2_M2 = 0.5 * 1.204 * 2.30 * 0.30  # = 0.41538


def test_preset_is_the_documented_sedan() -> None:
    assert PRESETS["midsize_sedan"] is VP
    assert (VP.mass_kg, VP.effective_mass_kg) == (1600.0, pytest.approx(1680.0))
    assert pytest.approx(141.21576) == ROLL_N
    assert pytest.approx(0.41538) == AERO_N_S2_M2


def test_unknown_preset_suggests_the_known_one() -> None:
    with pytest.raises(KeyError, match="did you mean 'midsize_sedan'"):
        get_preset("midsize-sedan")


@pytest.mark.parametrize(
    "bad", [{"mass_kg": -1.0}, {"mass_kg": math.nan}, {"engine_efficiency": 1.2}, {"inertia_factor": 0.9}]
)
def test_invalid_parameters_are_rejected(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(bad))):
        VehicleParams(**bad)


# --- road load, eq. (14) -----------------------------------------------------------------------------------


def test_road_load_flat_10_mps() -> None:
    # 1600 x 9.80665 x 0.009 + 0.41538 x 10^2 = 141.21576 + 41.538 = 182.75376 N
    expected = 1600 * 9.80665 * 0.009 + 0.5 * 1.204 * 2.30 * 0.30 * 10.0**2
    assert expected == pytest.approx(182.75376)
    assert float(dynamics.road_load_n(VP, 10.0)) == pytest.approx(182.75376, abs=1e-6)


def test_road_load_uphill_3_percent_20_mps() -> None:
    # theta = atan(0.03): cos = 1/sqrt(1.0009) = 0.9995504, sin = 0.03/sqrt(1.0009) = 0.0299865
    # 141.21576 x 0.9995504 + 0.41538 x 400 + 1600 x 9.80665 x 0.0299865 = 141.15226 + 166.152 + 470.50752
    theta = math.atan(0.03)
    expected = (
        ROLL_N * (1 / math.sqrt(1.0009))
        + AERO_N_S2_M2 * 20.0**2
        + 1600 * 9.80665 * (0.03 / math.sqrt(1.0009))
    )
    assert expected == pytest.approx(777.81178, abs=1e-4)
    assert float(dynamics.road_load_n(VP, 20.0, theta)) == pytest.approx(777.81178, abs=1e-4)


def test_road_load_downhill_5_percent_25_mps_is_negative() -> None:
    # theta = atan(-0.05): cos = 1/sqrt(1.0025) = 0.9987523, sin = -0.05/sqrt(1.0025) = -0.0499376
    # 141.21576 x 0.9987523 + 0.41538 x 625 - 1600 x 9.80665 x 0.0499376 = 141.03957 + 259.6125 - 783.55317
    theta = math.atan(-0.05)
    expected = ROLL_N / math.sqrt(1.0025) + AERO_N_S2_M2 * 25.0**2 - 1600 * 9.80665 * 0.05 / math.sqrt(1.0025)
    assert expected == pytest.approx(-382.90110, abs=1e-4)
    assert float(dynamics.road_load_n(VP, 25.0, theta)) == pytest.approx(-382.90110, abs=1e-4)


def test_road_load_at_standstill_is_only_the_grade() -> None:
    assert float(dynamics.road_load_n(VP, 0.0)) == 0.0  # no rolling resistance, no drag when stopped
    assert float(dynamics.road_load_n(VP, 0.0, math.atan(0.04))) == pytest.approx(
        1600 * 9.80665 * 0.04 / math.sqrt(1.0016)
    )


def test_road_load_broadcasts_speed_against_grade() -> None:
    out = dynamics.road_load_n(VP, np.array([[0.0], [10.0]]), np.array([0.0, 0.02]))
    assert out.shape == (2, 2)
    assert out[1, 0] == pytest.approx(182.75376, abs=1e-6)


# --- power at the wheels, eq. (15) -------------------------------------------------------------------------


def test_power_accelerating_at_15_mps() -> None:
    # (1680 x 1.0 + 141.21576 + 0.41538 x 225) x 15 = (1680 + 141.21576 + 93.4605) x 15 = 1914.67626 x 15
    expected = (1.05 * 1600 * 1.0 + ROLL_N + AERO_N_S2_M2 * 15.0**2) * 15.0
    assert expected == pytest.approx(28720.1439, abs=1e-3)
    assert float(dynamics.wheel_power_w(VP, 15.0, 1.0)) == pytest.approx(28720.1439, abs=1e-3)
    assert float(dynamics.tractive_force_n(VP, 15.0, 1.0)) == pytest.approx(1914.67626, abs=1e-4)


def test_power_cruising_uphill_at_20_mps() -> None:
    # 777.81178 N x 20 m/s
    assert float(dynamics.wheel_power_w(VP, 20.0, 0.0, math.atan(0.03))) == pytest.approx(
        15556.2355, abs=1e-3
    )


def test_power_braking_downhill_is_negative() -> None:
    # (1680 x -0.5 - 382.90110) x 25 = -1222.9011 x 25 = -30572.5275 W
    assert float(dynamics.wheel_power_w(VP, 25.0, -0.5, math.atan(-0.05))) == pytest.approx(
        -30572.5275, abs=1e-3
    )


# --- input limits, eq. (10)-(11) ---------------------------------------------------------------------------

P_AVAIL_W = 0.90 * (130_000 - 800)  # = 116,280 W at the tyres
CROSSOVER_MPS = P_AVAIL_W / 6500  # = 17.889 m/s: force-limited below, power-limited above


def test_tractive_force_is_force_limited_at_low_speed_and_power_limited_at_high_speed() -> None:
    assert pytest.approx(116_280.0) == P_AVAIL_W
    assert pytest.approx(17.8892, abs=1e-4) == CROSSOVER_MPS
    f = dynamics.max_tractive_force_n(VP, np.array([0.0, 5.0, 17.0, 19.0, 30.0]))
    np.testing.assert_allclose(f, [6500.0, 6500.0, 6500.0, 116_280 / 19, 116_280 / 30])
    assert f[-1] == pytest.approx(3876.0)


def test_accel_limit_power_limited_at_30_mps() -> None:
    # (116280 / 30 - 141.21576 - 0.41538 x 900) / 1680 = (3876 - 515.05776) / 1680 = 2.000561 m/s^2
    a_min, a_max = dynamics.accel_limits_mps2(VP, 30.0)
    assert float(a_max) == pytest.approx(2.000561, abs=1e-6)
    assert float(a_min) == -8.0


def test_accel_limit_force_limited_at_5_mps() -> None:
    # (6500 - 141.21576 - 0.41538 x 25) / 1680 = 6348.39974 / 1680 = 3.778809 m/s^2
    _, a_max = dynamics.accel_limits_mps2(VP, 5.0)
    assert float(a_max) == pytest.approx(3.778809, abs=1e-6)


def test_accel_limit_falls_with_speed_and_grade_and_brake_limit_is_constant() -> None:
    v = np.linspace(0.0, 40.0, 81)
    a_min, a_max = dynamics.accel_limits_mps2(VP, v)
    assert np.all(np.diff(a_max) < 0)
    np.testing.assert_array_equal(a_min, np.full_like(v, -8.0))
    _, a_up = dynamics.accel_limits_mps2(VP, v, math.atan(0.06))
    np.testing.assert_allclose(a_max - a_up, 1600 * 9.80665 * (0.06 / math.sqrt(1.0036)) / 1680, rtol=1e-3)
    # Steady 40 m/s on a 6 % climb needs 0.41538 x 1600 + 141.2 + 940.5 N = 1746 N < 116280 / 40 = 2907 N.
    assert np.all(a_up > 0)


# --- integration, eq. (2)-(3) ------------------------------------------------------------------------------


def test_step_integrates_constant_acceleration_exactly() -> None:
    pos, v, a = dynamics.step(VP, 100.0, 10.0, 1.0, 0.0, 0.1)
    assert (v, a) == (pytest.approx(10.1), 1.0)
    assert pos == pytest.approx(100.0 + 0.5 * (10.0 + 10.1) * 0.1)  # 101.005 m


def test_step_clamps_the_command_to_the_vehicle_limits() -> None:
    _, v, a = dynamics.step(VP, 0.0, 30.0, 10.0, 0.0, 0.1)
    assert a == pytest.approx(2.000561, abs=1e-6)
    assert v == pytest.approx(30.0 + 0.2000561, abs=1e-6)
    _, v, a = dynamics.step(VP, 0.0, 30.0, -50.0, 0.0, 0.1)
    assert a == -8.0 and v == pytest.approx(29.2)


def test_step_stops_exactly_within_the_period() -> None:
    # 1 m/s braking at 8 m/s^2 stops after 0.125 s and 0.5 x 1 x 0.125 = 0.0625 m, inside a 1 s period.
    pos, v, a = dynamics.step(VP, 50.0, 1.0, -8.0, 0.0, 1.0)
    assert v == 0.0
    assert pos == pytest.approx(50.0625)
    assert a == pytest.approx(-1.0)  # the mean deceleration over the period: -v / dt


def test_stopped_car_stays_put_when_braking() -> None:
    assert dynamics.step(VP, 12.0, 0.0, -3.0, 0.0, 0.1)[:2] == (12.0, 0.0)


def test_full_brake_from_20_mps_stops_in_25_m_and_never_reverses() -> None:
    # v^2 / (2 a) = 400 / 16 = 25 m
    pos, v = 0.0, 20.0
    for _ in range(40):
        pos_new, v, _a = dynamics.step(VP, pos, v, -8.0, 0.0, 0.1)
        assert v >= 0.0 and pos_new >= pos
        pos = pos_new
    assert v == 0.0
    assert pos == pytest.approx(25.0, abs=1e-9)


def test_speed_never_goes_negative_for_random_commands() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        pos, v = 0.0, float(rng.uniform(0.0, 35.0))
        grade = math.atan(float(rng.uniform(-0.08, 0.08)))
        for _k in range(50):
            dt = float(rng.choice([0.05, 0.1, 0.5, 1.0]))
            pos_new, v, a = dynamics.step(VP, pos, v, float(rng.uniform(-12.0, 6.0)), grade, dt)
            assert v >= 0.0 and math.isfinite(v) and math.isfinite(a)
            assert pos_new >= pos
            pos = pos_new
