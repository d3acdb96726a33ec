"""Fuel models: plausible economy and idle of the midsize sedan, fuel cut-off, monotonicity, one code path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ecodrive.units import MPH_TO_MPS
from ecodrive.vehicle.fuel import FUEL_MODELS, FuelModel, PaperFuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams, get_preset

VP = get_preset("midsize_sedan")
US_GALLON_L = 3.785411784
MILE_M = 1609.344


@pytest.fixture(params=sorted(FUEL_MODELS), ids=sorted(FUEL_MODELS))
def model(request: pytest.FixtureRequest) -> FuelModel:
    return get_fuel_model(request.param, VP)


def _mpg(model: FuelModel, speed_mps: float, grade_rad: float = 0.0) -> float:
    rate_g_s = float(model.rate_g_s(speed_mps, 0.0, grade_rad))
    gallons_per_s = rate_g_s / VP.fuel_density_g_per_l / US_GALLON_L
    return speed_mps / MILE_M / gallons_per_s


def test_registry_and_unknown_name() -> None:
    assert {"paper", "willans"} <= set(FUEL_MODELS)
    for name in FUEL_MODELS:
        assert get_fuel_model(name, VP).name == name
    with pytest.raises(KeyError, match="paper"):
        get_fuel_model("diesel", VP)


def test_steady_50_mph_on_the_flat_gives_35_to_50_mpg(model: FuelModel) -> None:
    assert 35.0 <= _mpg(model, 50 * MPH_TO_MPS) <= 50.0


def test_idle_burns_half_to_1_2_litres_per_hour(model: FuelModel) -> None:
    litres_per_h = float(model.rate_g_s(0.0, 0.0)) * 3600 / VP.fuel_density_g_per_l
    assert 0.5 <= litres_per_h <= 1.2


@pytest.mark.parametrize(
    ("speed_mps", "accel_mps2", "grade"),
    [
        (20.0, -2.0, 0.0),  # braking on the flat
        (15.0, 0.0, -0.08),  # coasting down an 8 % hill: grade force exceeds the road load
        (30.0, -0.5, 0.0),  # gentle deceleration at speed
        (0.0, 0.0, 0.10),  # standing on a hill
    ],
)
def test_fuel_cut_off_negative_power_gives_idle_rate(
    model: FuelModel, speed_mps: float, accel_mps2: float, grade: float
) -> None:
    idle = float(model.rate_g_s(0.0, 0.0))
    assert float(model.rate_g_s(speed_mps, accel_mps2, math.atan(grade))) == idle


def test_idle_is_the_floor_everywhere(model: FuelModel) -> None:
    v = np.linspace(0.0, 40.0, 41)[:, None, None]
    a = np.linspace(-4.0, 3.0, 15)[None, :, None]
    g = np.arctan(np.linspace(-0.1, 0.1, 9))[None, None, :]
    rate = model.rate_g_s(v, a, g)
    assert rate.shape == (41, 15, 9)
    assert np.all(np.isfinite(rate))
    assert rate.min() == float(model.rate_g_s(0.0, 0.0))


def test_fuel_rises_with_grade(model: FuelModel) -> None:
    grades = np.arctan([0.0, 0.01, 0.02, 0.04, 0.06, 0.08])
    rate = model.rate_g_s(15.0, 0.0, grades)
    assert np.all(np.diff(rate) > 0), rate
    assert _mpg(model, 20.0, math.atan(0.04)) < 0.6 * _mpg(model, 20.0)


def test_fuel_rises_with_acceleration(model: FuelModel) -> None:
    rate = model.rate_g_s(15.0, np.array([0.0, 0.25, 0.5, 1.0, 1.5, 2.0]))
    assert np.all(np.diff(rate) > 0), rate


def test_heavier_car_burns_more(model: FuelModel) -> None:
    heavy = type(model)(VP.replace(mass_kg=2000.0))
    assert float(heavy.rate_g_s(15.0, 1.0)) > float(model.rate_g_s(15.0, 1.0))


def test_numpy_rate_agrees_with_the_jit_function(model: FuelModel) -> None:
    rng = np.random.default_rng(3)
    v = rng.uniform(0.0, 40.0, 400)
    a = rng.uniform(-4.0, 3.0, 400)
    g = np.arctan(rng.uniform(-0.1, 0.1, 400))
    v[:20] = 0.0  # standstill exercises the "no rolling resistance" branch
    p = model.jit_params()
    fn = model.jit_rate
    scalar = np.array([fn(vi, ai, math.sin(gi), math.cos(gi), p) for vi, ai, gi in zip(v, a, g, strict=True)])
    np.testing.assert_allclose(model.rate_g_s(v, a, g), scalar, rtol=1e-12, atol=0.0)


def test_paper_model_against_hand_calculation() -> None:
    # 20 m/s, flat, steady: P = (141.21576 + 0.41538 x 400) x 20 = 307.36776 x 20 = 6147.3552 W
    # eq. (16): (6147.3552 / 0.90 + 800) / 0.25 / 43000 = 7630.3947 / 10750 = 0.709804 g/s
    power_w = (1600 * 9.80665 * 0.009 + 0.5 * 1.204 * 2.30 * 0.30 * 20.0**2) * 20.0
    expected = (power_w / 0.90 + 800.0) / 0.25 / 43_000.0
    assert expected == pytest.approx(0.709804, abs=1e-6)
    assert float(PaperFuelModel(VP).rate_g_s(20.0, 0.0)) == pytest.approx(0.709804, abs=1e-6)


def test_paper_model_idle_is_the_vehicle_idle_rate() -> None:
    vp = VehicleParams(idle_fuel_rate_g_s=0.2)
    assert float(PaperFuelModel(vp).rate_g_s(0.0, 0.0)) == 0.2
