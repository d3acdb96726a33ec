"""Vehicle parameter sets, looked up by name.

Every parameter carries its unit in its name and a source or reasoning in its docstring. The preset
``midsize_sedan`` stands for a 2.5 L four-cylinder, front-wheel-drive, midsize gasoline sedan (the class of the paper's
"midsized vehicle powertrain", e.g. a Toyota Camry / Honda Accord / Ford Fusion of model years 2015-2020).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, fields

_PLAUSIBLE: dict[str, tuple[float, float]] = {
    "mass_kg": (400.0, 40_000.0),
    "inertia_factor": (1.0, 1.5),
    "drag_coefficient": (0.1, 1.5),
    "frontal_area_m2": (0.5, 12.0),
    "rolling_coefficient": (0.001, 0.05),
    "air_density_kg_m3": (0.6, 1.5),
    "accessory_power_w": (0.0, 20_000.0),
    "idle_fuel_rate_g_s": (0.01, 5.0),
    "fuel_lhv_j_per_g": (10_000.0, 60_000.0),
    "fuel_density_g_per_l": (500.0, 1000.0),
    "max_power_w": (10_000.0, 1_000_000.0),
    "max_tractive_force_n": (500.0, 200_000.0),
    "max_brake_decel_mps2": (1.0, 12.0),
    "engine_displacement_l": (0.5, 20.0),
    "idle_engine_speed_rpm": (300.0, 1500.0),
    "length_m": (2.0, 25.0),
}
"""Ranges outside which a vehicle parameter is taken for a typo (road vehicles, from city cars to trucks)."""


@dataclass(frozen=True)
class VehicleParams:
    """Longitudinal model parameters of one vehicle (eq. 3, 10-11, 13-16 of the paper)."""

    name: str = "midsize_sedan"
    """Preset name."""
    mass_kg: float = 1600.0
    """Test mass: curb mass ~1,500 kg (Camry 2.5 L: 1,460-1,560 kg) plus driver and fuel [kg]."""
    inertia_factor: float = 1.05
    """Rotating-inertia factor m_e / m (wheels, driveline, engine): 1.03-1.07 for passenger cars in top gears
    (Gillespie, Fundamentals of Vehicle Dynamics, 1992, ch. 2); 1.05 as a trip average [-]."""
    drag_coefficient: float = 0.30
    """Aerodynamic drag coefficient C_D: 0.28-0.30 for current midsize sedans (manufacturer data) [-]."""
    frontal_area_m2: float = 2.30
    """Frontal area A_f: ~0.84 x width x height = 0.84 x 1.84 m x 1.45 m (Wong, Theory of Ground Vehicles) [m^2]."""
    rolling_coefficient: float = 0.009
    """Rolling resistance coefficient r0 of passenger-car radial tyres on asphalt: 0.007-0.012 (Wong, 2008) [-]."""
    air_density_kg_m3: float = 1.204
    """Air density at 20 C, sea level [kg/m^3]."""
    transmission_efficiency: float = 0.90
    """Driveline (automatic transmission + final drive) efficiency eta_t: 0.85-0.93 (Guzzella & Sciarretta, 2013) [-]."""
    engine_efficiency: float = 0.25
    """Average brake efficiency eta_e of the paper's eq. (16): spark-ignition engines reach ~0.35 at best and
    0.20-0.30 over urban driving (Heywood, 2018); 0.25 puts steady 50 mph at ~45 mpg, the published highway figure
    of this class [-]."""
    accessory_power_w: float = 800.0
    """Accessory load P_accessories (alternator, pumps, HVAC fan): 0.5-1.0 kW typical (NREL FASTSim defaults) [W]."""
    idle_fuel_rate_g_s: float = 0.166
    """Fuel rate at idle, including the accessories: 0.8 L/h (a warm 2.5 L engine at ~700 rpm; US DOE quotes
    0.6-1.3 L/h for light-duty gasoline cars) x 745 g/L [g/s]."""
    fuel_lhv_j_per_g: float = 43_000.0
    """Lower heating value of gasoline (E10 ~42.6-43.4 MJ/kg) [J/g]."""
    fuel_density_g_per_l: float = 745.0
    """Density of gasoline at 15 C (EN 228: 720-775 kg/m^3) [g/L]."""
    max_power_w: float = 130_000.0
    """Maximum engine power: 2.5 L four-cylinder engines of this class are rated 130-150 kW (e.g. 2018 Camry 2.5 L:
    151 kW); 130 kW leaves margin for the accessories and the driveline [W]."""
    max_tractive_force_n: float = 6_500.0
    """Tractive force limit at low speed: 240 N m x 1st gear 3.3 x final drive 2.8 x eta_t / 0.33 m wheel radius
    (torque-limited region of eq. 10) [N]."""
    max_brake_decel_mps2: float = 8.0
    """Maximum braking deceleration F_b,max / m on dry asphalt: ~0.8 g (tyre-road friction ~0.85) [m/s^2]."""
    engine_displacement_l: float = 2.5
    """Engine displacement, used by the Willans-line fuel model [L]."""
    idle_engine_speed_rpm: float = 700.0
    """Engine idle speed, used by the Willans-line fuel model [rpm]."""
    length_m: float = 4.9
    """Vehicle length (for gaps and SUMO's vType) [m]."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("name",):
                continue
            if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}")
            if value <= 0:
                raise ValueError(f"{f.name} must be positive, got {value!r}")
        for name, (low, high) in _PLAUSIBLE.items():
            value = getattr(self, name)
            if not low <= value <= high:
                raise ValueError(f"{name} = {value:g} is outside the plausible range [{low:g}, {high:g}]")
        for name in ("transmission_efficiency", "engine_efficiency"):
            if getattr(self, name) > 1:
                raise ValueError(f"{name} must be at most 1, got {getattr(self, name)!r}")
        if self.inertia_factor < 1:
            raise ValueError(f"inertia_factor must be at least 1, got {self.inertia_factor!r}")

    @property
    def effective_mass_kg(self) -> float:
        """m_e = inertia_factor x mass, the mass that resists acceleration (eq. 15) [kg]."""
        return self.inertia_factor * self.mass_kg

    def replace(self, **changes: float) -> VehicleParams:
        """A copy with some parameters changed (validated)."""
        return dataclasses.replace(self, **changes)


PRESETS: dict[str, VehicleParams] = {
    "midsize_sedan": VehicleParams(),
}
"""Vehicle presets by name."""


def get_preset(name: str) -> VehicleParams:
    """Look up a preset by name; a clear error names the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(PRESETS), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise KeyError(f"unknown vehicle preset {name!r}{hint} (known: {', '.join(PRESETS)})") from None


def validate_overrides(preset: str, overrides: dict[str, object]) -> tuple[str, str] | None:
    """Check a scenario's ``[vehicle]`` table; return ``(key, reason)`` of the first problem or ``None``."""
    if preset not in PRESETS:
        close = difflib.get_close_matches(preset, list(PRESETS), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else f"; known: {', '.join(PRESETS)}"
        return "preset", f"unknown vehicle preset {preset!r}{hint}"
    names = [f.name for f in fields(VehicleParams) if f.name != "name"]
    for key, value in overrides.items():
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            return key, f"unknown key{hint}"
        if not isinstance(value, int | float) or isinstance(value, bool):
            return key, f"must be a number (got {type(value).__name__} {value!r})"
    try:
        PRESETS[preset].replace(**overrides)  # type: ignore[arg-type]
    except ValueError as exc:
        msg = str(exc)
        return msg.split(" ", 1)[0], msg
    return None


def vehicle_from_spec(preset: str, overrides: dict[str, float]) -> VehicleParams:
    """The vehicle a scenario's ``[vehicle]`` table describes."""
    return get_preset(preset).replace(**{k: float(v) for k, v in overrides.items()})
