"""Fuel models: fuel mass rate [g/s] from speed [m/s], acceleration [m/s^2] and grade [rad].

Every model implements :class:`FuelModel`. Each also exposes a numba-compiled scalar function ``jit_rate(v, a, sin_g,
cos_g, p)`` with its parameter vector ``p = model.jit_params()``, so the DP kernel evaluates the same equations at
compiled speed. The numpy method :meth:`FuelModel.rate_g_s` calls that very function: one implementation per model.

Fuel cut-off convention (both models): when the power at the wheels is negative (braking, or coasting down a hill
steeper than the road load), the engine only keeps idling and running the accessories, so the fuel rate is the idle
rate. Idle is also the floor of the rate at any operating point (the engine never burns less than at idle).
"""

from __future__ import annotations

import abc
import math
from typing import Any, Protocol

import numba
import numpy as np
from numpy.typing import ArrayLike

from ecodrive.units import GRAVITY_MPS2
from ecodrive.vehicle.params import VehicleParams

# Parameter vector layout shared by every jit fuel function.
P_MASS, P_MEFF, P_AERO, P_R0, P_ETA_T, P_ETA_E, P_ACC, P_IDLE, P_LHV = range(9)
P_EXTRA = 9  # model-specific parameters start here

_SCALARS = frozenset({float, int, np.float64})
"""Types :meth:`FuelModel.rate_g_s` evaluates without numpy broadcasting (one operating point)."""


def _base_params(vp: VehicleParams) -> list[float]:
    return [
        vp.mass_kg,
        vp.effective_mass_kg,
        0.5 * vp.air_density_kg_m3 * vp.frontal_area_m2 * vp.drag_coefficient,
        vp.rolling_coefficient,
        vp.transmission_efficiency,
        vp.engine_efficiency,
        vp.accessory_power_w,
        vp.idle_fuel_rate_g_s,
        vp.fuel_lhv_j_per_g,
    ]


@numba.njit(cache=True, fastmath=False)
def jit_wheel_power_w(v: float, a: float, sin_g: float, cos_g: float, p: np.ndarray) -> float:
    """Eq. (15) at the wheels [W] (rolling resistance only when moving)."""
    roll = p[P_MASS] * GRAVITY_MPS2 * p[P_R0] * cos_g if v > 0.0 else 0.0
    force = p[P_MEFF] * a + p[P_AERO] * v * v + roll + p[P_MASS] * GRAVITY_MPS2 * sin_g
    return force * v


@numba.njit(cache=True, fastmath=False)
def jit_paper_rate(v: float, a: float, sin_g: float, cos_g: float, p: np.ndarray) -> float:
    """Eq. (16): (P / eta_t + P_acc) / eta_e / LHV [g/s], floored at idle, idle under fuel cut-off (P < 0)."""
    power = jit_wheel_power_w(v, a, sin_g, cos_g, p)
    if power <= 0.0:
        return p[P_IDLE]
    rate = (power / p[P_ETA_T] + p[P_ACC]) / p[P_ETA_E] / p[P_LHV]
    return rate if rate > p[P_IDLE] else p[P_IDLE]


# Willans-line parameters (after the base block).
W_EFF, W_PME0, W_DISP, W_IDLE_RAD, W_RWHEEL, W_FINAL, W_UPSHIFT_RAD, W_NGEAR = range(P_EXTRA, P_EXTRA + 8)
W_GEARS = P_EXTRA + 8


@numba.njit(cache=True, fastmath=False)
def jit_engine_speed_rad_s(v: float, p: np.ndarray) -> float:
    """Engine speed from the shift schedule: the highest gear that keeps the engine above the upshift speed."""
    wheel = v / p[W_RWHEEL]
    n = int(p[W_NGEAR])
    omega = wheel * p[W_GEARS] * p[W_FINAL]
    for k in range(n - 1, -1, -1):
        omega_k = wheel * p[W_GEARS + k] * p[W_FINAL]
        if omega_k >= p[W_UPSHIFT_RAD]:
            omega = omega_k
            break
    return omega if omega > p[W_IDLE_RAD] else p[W_IDLE_RAD]


@numba.njit(cache=True, fastmath=False)
def jit_willans_rate(v: float, a: float, sin_g: float, cos_g: float, p: np.ndarray) -> float:
    """Willans line: P_fuel = (P_engine + p_me0 V_d omega / 4 pi) / e [W] -> g/s; idle under fuel cut-off."""
    power = jit_wheel_power_w(v, a, sin_g, cos_g, p)
    omega = jit_engine_speed_rad_s(v, p)
    friction = p[W_PME0] * p[W_DISP] * omega / (4.0 * math.pi)
    idle = (p[W_PME0] * p[W_DISP] * p[W_IDLE_RAD] / (4.0 * math.pi) + p[P_ACC]) / p[W_EFF] / p[P_LHV]
    if power <= 0.0:
        return idle
    rate = (power / p[P_ETA_T] + p[P_ACC] + friction) / p[W_EFF] / p[P_LHV]
    return rate if rate > idle else idle


@numba.njit(cache=True)
def _paper_rate_array(v: np.ndarray, a: np.ndarray, g: np.ndarray, p: np.ndarray) -> np.ndarray:
    out = np.empty(v.shape[0])
    for i in range(v.shape[0]):
        out[i] = jit_paper_rate(v[i], a[i], math.sin(g[i]), math.cos(g[i]), p)
    return out


@numba.njit(cache=True)
def _willans_rate_array(v: np.ndarray, a: np.ndarray, g: np.ndarray, p: np.ndarray) -> np.ndarray:
    out = np.empty(v.shape[0])
    for i in range(v.shape[0]):
        out[i] = jit_willans_rate(v[i], a[i], math.sin(g[i]), math.cos(g[i]), p)
    return out


class FuelModel(Protocol):
    """Fuel rate from the vehicle's operating point."""

    name: str
    vehicle: VehicleParams

    def rate_g_s(self, speed_mps: ArrayLike, accel_mps2: ArrayLike, grade_rad: ArrayLike = 0.0) -> np.ndarray:
        """Fuel mass rate [g/s]."""
        ...

    def jit_params(self) -> np.ndarray:
        """Parameter vector of :attr:`jit_rate`."""
        ...

    @property
    def jit_rate(self) -> Any:
        """numba-compiled ``f(v, a, sin_g, cos_g, p) -> g/s``."""
        ...


class _JitFuelModel(abc.ABC):
    name = "base"
    _fn: Any = None
    _array_fn: Any = None

    def __init__(self, vehicle: VehicleParams) -> None:
        self.vehicle = vehicle

    @property
    def jit_rate(self) -> Any:
        return type(self)._fn

    @abc.abstractmethod
    def jit_params(self) -> np.ndarray:
        """Parameter vector of :attr:`jit_rate` (each model lays out its own after the shared base block)."""

    def rate_g_s(self, speed_mps: ArrayLike, accel_mps2: ArrayLike, grade_rad: ArrayLike = 0.0) -> np.ndarray:
        if type(speed_mps) in _SCALARS and type(accel_mps2) in _SCALARS and type(grade_rad) in _SCALARS:
            # one operating point in plain numbers (the control loop): no broadcasting
            g0 = float(grade_rad)  # type: ignore[arg-type]
            return np.asarray(
                self.jit_rate(
                    float(speed_mps),  # type: ignore[arg-type]
                    float(accel_mps2),  # type: ignore[arg-type]
                    math.sin(g0),
                    math.cos(g0),
                    self.jit_params(),
                )
            )
        v, a, g = np.broadcast_arrays(
            np.asarray(speed_mps, float), np.asarray(accel_mps2, float), np.asarray(grade_rad, float)
        )
        shape = v.shape
        if v.size == 1:
            p = self.jit_params()
            g0 = float(g.ravel()[0])
            return np.asarray(
                self.jit_rate(float(v.ravel()[0]), float(a.ravel()[0]), math.sin(g0), math.cos(g0), p)
            ).reshape(shape)
        out = type(self)._array_fn(
            np.ascontiguousarray(v.ravel()),
            np.ascontiguousarray(a.ravel()),
            np.ascontiguousarray(g.ravel()),
            self.jit_params(),
        )
        return out.reshape(shape)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.vehicle.name})"


class PaperFuelModel(_JitFuelModel):
    """The paper's eq. (16) with a constant engine efficiency ``engine_efficiency`` and transmission efficiency."""

    name = "paper"
    _fn = jit_paper_rate
    _array_fn = _paper_rate_array

    def jit_params(self) -> np.ndarray:
        return np.array(_base_params(self.vehicle), dtype=np.float64)


class WillansFuelModel(_JitFuelModel):
    """Willans-line engine model, whose efficiency depends on the operating point (load and engine speed).

    Fuel power = (engine output power + friction power) / e, with e the Willans slope (indicated efficiency) and
    friction power p_me0 V_d omega / (4 pi) of a four-stroke engine (Guzzella and Sciarretta, *Vehicle Propulsion
    Systems*, 3rd ed., Springer 2013, sec. 3.1-3.2: e ~ 0.4, p_me0 ~ 1-1.5 bar for SI engines). Engine speed comes
    from a six-speed automatic's ratios and an economy shift schedule (upshift as soon as the engine stays above
    ``upshift_rpm``). Brake efficiency therefore rises with load, from 0 at idle to ~e (1 - friction share) near
    full load, as measured on real engines.
    """

    name = "willans"
    _fn = jit_willans_rate
    _array_fn = _willans_rate_array

    def __init__(
        self,
        vehicle: VehicleParams,
        willans_efficiency: float = 0.36,
        friction_mep_pa: float = 1.3e5,
        wheel_radius_m: float = 0.33,
        final_drive: float = 2.8,
        gear_ratios: tuple[float, ...] = (3.30, 1.90, 1.42, 1.00, 0.75, 0.60),
        upshift_rpm: float = 1250.0,
    ) -> None:
        super().__init__(vehicle)
        self.willans_efficiency = willans_efficiency
        """Willans slope e (indicated efficiency) [-]."""
        self.friction_mep_pa = friction_mep_pa
        """Friction mean effective pressure p_me0 [Pa]."""
        self.wheel_radius_m = wheel_radius_m
        """Dynamic tyre radius of a 215/55 R17 tyre [m]."""
        self.final_drive = final_drive
        """Final drive ratio [-]."""
        self.gear_ratios = gear_ratios
        """Gear ratios of a six-speed automatic (e.g. Aisin U760E) [-]."""
        self.upshift_rpm = upshift_rpm
        """Economy shift schedule: highest gear keeping the engine above this speed [rpm]."""

    def jit_params(self) -> np.ndarray:
        rpm = 2 * math.pi / 60
        vp = self.vehicle
        extra = [
            self.willans_efficiency,
            self.friction_mep_pa,
            vp.engine_displacement_l * 1e-3,
            vp.idle_engine_speed_rpm * rpm,
            self.wheel_radius_m,
            self.final_drive,
            self.upshift_rpm * rpm,
            float(len(self.gear_ratios)),
            *self.gear_ratios,
        ]
        return np.array(_base_params(vp) + extra, dtype=np.float64)


FUEL_MODELS: dict[str, type[_JitFuelModel]] = {
    "paper": PaperFuelModel,
    "willans": WillansFuelModel,
}
"""Fuel models by name; the default is ``paper`` (the paper's eq. 16)."""

DEFAULT_FUEL_MODEL = "paper"


def get_fuel_model(name: str, vehicle: VehicleParams) -> FuelModel:
    """Build a fuel model by name for a vehicle; a clear error names the known models."""
    try:
        cls = FUEL_MODELS[name]
    except KeyError:
        raise KeyError(f"unknown fuel model {name!r} (known: {', '.join(FUEL_MODELS)})") from None
    return cls(vehicle)
