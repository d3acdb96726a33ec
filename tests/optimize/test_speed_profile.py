"""SpeedProfile: interpolation a controller can track, totals, and files that are never left half-written."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ecodrive.optimize import DPConfig, SpeedProfile, solve_eco_cruise
from ecodrive.optimize.profile import COLUMNS


@pytest.fixture(scope="module")
def prof(route_factory, car, paper):
    route = route_factory(
        [
            {"length_m": 300.0, "speed_limit_kmh": 50.0},
            {"length_m": 400.0, "speed_limit_kmh": 70.0, "end_elevation_m": 10.0},
        ],
        stops=[300.0],
    )
    return solve_eco_cruise(route, car, paper, DPConfig())


def test_interpolation_follows_constant_acceleration(prof):
    s, v, a, t = prof.s_m, prof.v_mps, prof.a_mps2, prof.t_s
    np.testing.assert_allclose(prof.speed_at(s), v, atol=1e-12)
    np.testing.assert_allclose(prof.time_at(s), t, atol=1e-9)
    x = s[:-1] + 0.3 * np.diff(s)
    vx = prof.speed_at(x)
    np.testing.assert_allclose(vx**2, v[:-1] ** 2 + 2 * a[:-1] * (x - s[:-1]), atol=1e-9)
    np.testing.assert_allclose(prof.accel_at(x), a[:-1])
    np.testing.assert_allclose(prof.time_at(x) - t[:-1], 2 * (x - s[:-1]) / (v[:-1] + vx), rtol=1e-9)
    assert prof.time_at(prof.s_m[-1]) == pytest.approx(prof.trip_time_s)
    assert np.all(np.diff(prof.time_at(np.linspace(0, prof.s_m[-1], 5000))) >= 0)


def test_scalars_in_scalars_out_and_clamping(prof):
    assert isinstance(prof.speed_at(123.4), float)
    assert isinstance(prof.accel_at(123.4), float)
    assert isinstance(prof.time_at(123.4), float)
    assert prof.speed_at(-5.0) == prof.v_mps[0] and prof.speed_at(1e6) == prof.v_mps[-1]
    assert prof.accel_at(-5.0) == 0.0 and prof.accel_at(1e6) == 0.0
    assert prof.time_at(1e6) == pytest.approx(prof.trip_time_s)
    assert prof.stop_positions_m == (300.0,)
    assert prof.speed_at(300.0) == 0.0


def test_a_car_applying_accel_at_reproduces_the_profile(route_factory, car, paper):
    """Integrate s' = v, v' = accel_at(s) from the profile's start: speeds and times match the profile."""
    route = route_factory([{"length_m": 600.0, "speed_limit_kmh": 60.0, "end_elevation_m": 9.0}])
    ref = solve_eco_cruise(route, car, paper, s_start_m=100.0, s_end_m=500.0, v_start_mps=8.0, v_end_mps=12.0)
    s, v, t, dt = 100.0, 8.0, 0.0, 1e-3
    samples = []
    while s < 500.0:
        a = ref.accel_at(s)
        v_new = v + a * dt
        s += 0.5 * (v + v_new) * dt
        v, t = v_new, t + dt
        if len(samples) < int(t):
            samples.append((s, v, t))
    assert v == pytest.approx(12.0, abs=0.05)
    assert t == pytest.approx(ref.trip_time_s, abs=0.05)
    for s_i, v_i, t_i in samples:
        assert v_i == pytest.approx(ref.speed_at(s_i), abs=0.05)
        assert t_i == pytest.approx(ref.time_at(s_i), abs=0.05)


def test_totals(prof):
    assert prof.fuel_g == prof.fuel_cum_g[-1]
    assert prof.trip_time_s == prof.t_s[-1]
    assert prof.cost == pytest.approx(prof.fuel_g + prof.time_weight_g_per_s * prof.trip_time_s)
    assert prof.mean_speed_mps == pytest.approx(prof.length_m / prof.trip_time_s)


def test_csv_round_trip(prof, tmp_path):
    path = prof.to_csv(tmp_path / "out" / "profile.csv")
    df = pd.read_csv(path)
    assert tuple(df.columns) == COLUMNS
    for name in COLUMNS:
        np.testing.assert_allclose(df[name].to_numpy(), getattr(prof, name), rtol=1e-8, atol=1e-9)
    pd.testing.assert_frame_equal(prof.to_pandas(), pd.DataFrame({c: getattr(prof, c) for c in COLUMNS}))


def test_interrupted_write_keeps_the_previous_file(prof, tmp_path, monkeypatch):
    path = tmp_path / "profile.csv"
    path.write_text("previous\n")

    def half_then_die(self, buf, **kwargs):
        buf.write("s_m,v_mps\n0.0,")
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_csv", half_then_die)
    with pytest.raises(KeyboardInterrupt):
        prof.to_csv(path)
    assert path.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["profile.csv"]


def test_invalid_profiles_are_rejected():
    ok = {name: np.array([0.0, 1.0]) for name in COLUMNS}
    ok["v_mps"] = np.array([0.0, 2.0])
    SpeedProfile(**ok)
    with pytest.raises(ValueError, match="shape"):
        SpeedProfile(**{**ok, "t_s": np.array([0.0, 1.0, 2.0])})
    with pytest.raises(ValueError, match="increasing"):
        SpeedProfile(**{**ok, "s_m": np.array([1.0, 1.0])})
    with pytest.raises(ValueError, match=">= 0"):
        SpeedProfile(**{**ok, "v_mps": np.array([0.0, -1.0])})
    prof = SpeedProfile(**ok)
    with pytest.raises(ValueError):
        prof.v_mps[0] = 3.0  # read-only
