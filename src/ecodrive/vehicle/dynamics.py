"""Longitudinal vehicle dynamics: road load (eq. 13-14), power (eq. 15), input limits (eq. 10-11), integration (eq. 2-3).

All functions accept scalars or numpy arrays (broadcast). Grades are in radians (``grade_rad = atan(rise/run)``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ecodrive.units import GRAVITY_MPS2
from ecodrive.vehicle.params import VehicleParams


def road_load_n(vp: VehicleParams, speed_mps: ArrayLike, grade_rad: ArrayLike = 0.0) -> np.ndarray:
    """Road load eq. (14): rolling + aerodynamic + grade force [N] at speed [m/s] and grade [rad]."""
    v = np.asarray(speed_mps, dtype=float)
    g = np.asarray(grade_rad, dtype=float)
    rolling = vp.mass_kg * GRAVITY_MPS2 * vp.rolling_coefficient * np.cos(g) * (v > 0)
    aero = 0.5 * vp.air_density_kg_m3 * vp.frontal_area_m2 * vp.drag_coefficient * v * v
    grade = vp.mass_kg * GRAVITY_MPS2 * np.sin(g)
    return rolling + aero + grade


def tractive_force_n(
    vp: VehicleParams, speed_mps: ArrayLike, accel_mps2: ArrayLike, grade_rad: ArrayLike = 0.0
) -> np.ndarray:
    """Force at the tyres F_x of eq. (15): m_e dv/dt + road load [N]."""
    return vp.effective_mass_kg * np.asarray(accel_mps2, dtype=float) + road_load_n(vp, speed_mps, grade_rad)


def wheel_power_w(
    vp: VehicleParams, speed_mps: ArrayLike, accel_mps2: ArrayLike, grade_rad: ArrayLike = 0.0
) -> np.ndarray:
    """Power at the wheels P = F_x v, eq. (15) [W]; negative when braking or coasting downhill."""
    return tractive_force_n(vp, speed_mps, accel_mps2, grade_rad) * np.asarray(speed_mps, dtype=float)


def max_tractive_force_n(vp: VehicleParams, speed_mps: ArrayLike) -> np.ndarray:
    """Upper input limit eq. (10) as a force at the tyres [N]: the low-speed torque limit, then constant power
    (engine power less accessories, through the driveline)."""
    v = np.maximum(np.asarray(speed_mps, dtype=float), 1e-3)
    p_avail = vp.transmission_efficiency * (vp.max_power_w - vp.accessory_power_w)
    return np.minimum(vp.max_tractive_force_n, p_avail / v)


def accel_limits_mps2(
    vp: VehicleParams, speed_mps: ArrayLike, grade_rad: ArrayLike = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """(a_min, a_max) the vehicle can produce at a speed and grade [m/s^2]: a_min from the brake limit eq. (11),
    a_max from the tractive force limit eq. (10) less the road load."""
    a_max = (
        max_tractive_force_n(vp, speed_mps) - road_load_n(vp, speed_mps, grade_rad)
    ) / vp.effective_mass_kg
    a_min = np.full_like(np.asarray(a_max, dtype=float), -vp.max_brake_decel_mps2)
    return a_min, a_max


def accel_limits_scalar_mps2(vp: VehicleParams, speed_mps: float, grade_rad: float) -> tuple[float, float]:
    """:func:`accel_limits_mps2` for one operating point, in plain floats (the control loop's fast path)."""
    v = speed_mps
    rolling = vp.mass_kg * GRAVITY_MPS2 * vp.rolling_coefficient * math.cos(grade_rad) if v > 0 else 0.0
    load = rolling + 0.5 * vp.air_density_kg_m3 * vp.frontal_area_m2 * vp.drag_coefficient * v * v
    load += vp.mass_kg * GRAVITY_MPS2 * math.sin(grade_rad)
    p_avail = vp.transmission_efficiency * (vp.max_power_w - vp.accessory_power_w)
    f_max = min(vp.max_tractive_force_n, p_avail / max(v, 1e-3))
    return -vp.max_brake_decel_mps2, (f_max - load) / vp.effective_mass_kg


def step(
    vp: VehicleParams, pos_m: float, speed_mps: float, accel_cmd_mps2: float, grade_rad: float, dt_s: float
) -> tuple[float, float, float]:
    """Integrate eq. (2)-(3) over one control period with the command clamped to the input limits.

    Returns (position [m], speed [m/s], realised acceleration [m/s^2]). The speed never goes below zero: a
    deceleration that would stop the car within the period stops it exactly (no creeping backwards).
    """
    a_min, a_max = accel_limits_scalar_mps2(vp, speed_mps, grade_rad)
    a = min(max(float(accel_cmd_mps2), a_min), a_max)
    v_new = speed_mps + a * dt_s
    if v_new < 0.0:
        t_stop = speed_mps / -a if a < 0 else 0.0
        ds = 0.5 * speed_mps * t_stop
        return pos_m + ds, 0.0, -speed_mps / dt_s
    return pos_m + 0.5 * (speed_mps + v_new) * dt_s, v_new, a
