"""Every mode by name: one registry, one way to build a mode.

A mode is built from :class:`ModeDeps`: the shared :class:`~ecodrive.control.types.ControllerParams`, the vehicle,
the Eco-Cruise reference, the fuel model the modes price fuel with (the scenario's) and :class:`ModeSettings`, the
parameters of every mode (each class documents its defaults and their sources). :func:`build_mode` builds one mode
by name; :data:`MODES` lists them. Every mode implements :class:`~ecodrive.control.types.Mode`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from ecodrive.control.modes.acc import AccMode, AccParams
from ecodrive.control.modes.cacc import CaccMode, CaccParams
from ecodrive.control.modes.eco_approach import EcoApproach, EcoApproachParams
from ecodrive.control.modes.eco_cacc import EcoCaccMode, EcoCaccParams
from ecodrive.control.modes.eco_cruise import EcoCruise, EcoCruiseParams
from ecodrive.control.modes.eco_departure import EcoDeparture, EcoDepartureParams
from ecodrive.control.modes.eco_stop import EcoStop, EcoStopParams
from ecodrive.control.modes.lane_change import LaneChangeMode, LaneChangeParams
from ecodrive.control.modes.leader_monitor import LeaderMonitor, LeaderMonitorParams
from ecodrive.control.modes.pass_at_green import PassAtGreen
from ecodrive.control.modes.pass_planning import PassAtGreenParams
from ecodrive.control.modes.transition import TransitionMode, TransitionParams
from ecodrive.control.types import ControllerParams, Mode, SpeedReference
from ecodrive.vehicle.fuel import FuelModel
from ecodrive.vehicle.params import VehicleParams


@dataclass(frozen=True)
class ModeSettings:
    """The parameters of every mode (each defaults to its class's documented defaults)."""

    eco_cruise: EcoCruiseParams = field(default_factory=EcoCruiseParams)
    pass_at_green: PassAtGreenParams = field(default_factory=PassAtGreenParams)
    eco_approach: EcoApproachParams = field(default_factory=EcoApproachParams)
    eco_departure: EcoDepartureParams = field(default_factory=EcoDepartureParams)
    eco_stop: EcoStopParams = field(default_factory=EcoStopParams)
    transition: TransitionParams = field(default_factory=TransitionParams)
    acc: AccParams = field(default_factory=AccParams)
    cacc: CaccParams = field(default_factory=CaccParams)
    eco_cacc: EcoCaccParams = field(default_factory=EcoCaccParams)
    leader_monitor: LeaderMonitorParams = field(default_factory=LeaderMonitorParams)
    lane_change: LaneChangeParams = field(default_factory=LaneChangeParams)

    def with_time_weight(self, time_weight_g_per_s: float) -> ModeSettings:
        """The same settings with every mode that prices time using ``time_weight_g_per_s`` [g/s]."""
        w = time_weight_g_per_s
        return dataclasses.replace(
            self,
            pass_at_green=dataclasses.replace(self.pass_at_green, time_weight_g_per_s=w),
            eco_departure=dataclasses.replace(self.eco_departure, time_weight_g_per_s=w),
            eco_stop=dataclasses.replace(self.eco_stop, time_weight_g_per_s=w),
        )


def _unknown(path: str, key: str, known: list[str]) -> ValueError:
    close = difflib.get_close_matches(key, known, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(known)})"
    return ValueError(f"{path}.{key}: unknown key{hint}")


def _override(obj: Any, values: Mapping[str, Any], path: str) -> Any:
    """``obj`` (a frozen parameter dataclass) with ``values`` replacing its fields, checked field by field."""
    if not isinstance(values, Mapping):
        raise ValueError(f"{path}: expected a table of parameters")
    known = [f.name for f in dataclasses.fields(obj)]
    changes: dict[str, Any] = {}
    for key, value in values.items():
        if key not in known:
            raise _unknown(path, key, known)
        current = getattr(obj, key)
        where = f"{path}.{key}"
        if dataclasses.is_dataclass(current):
            changes[key] = _override(current, value, where)
        elif isinstance(current, bool):
            if not isinstance(value, bool):
                raise ValueError(f"{where}: expected true or false, got {value!r}")
            changes[key] = value
        elif isinstance(current, int | float) or current is None:
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise ValueError(f"{where}: expected a finite number, got {value!r}")
            changes[key] = type(current)(value) if isinstance(current, int | float) else float(value)
            if isinstance(current, int) and changes[key] != value:
                raise ValueError(f"{where}: expected an integer, got {value!r}")
        elif isinstance(current, str):
            if not isinstance(value, str):
                raise ValueError(f"{where}: expected a string, got {value!r}")
            changes[key] = value
        else:
            raise ValueError(f"{where}: cannot be set from a scenario")
    try:
        return dataclasses.replace(obj, **changes)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def settings_from_overrides(
    overrides: Mapping[str, Mapping[str, Any]], base: ModeSettings | None = None
) -> ModeSettings:
    """``base`` (the defaults) with a scenario's ``[controller.modes.NAME]`` tables applied: NAME is a field of
    :class:`ModeSettings` (``lane_change``, ``cacc``, ...), each key one of that mode's parameters (nested tables for
    nested parameter sets, e.g. ``[controller.modes.lane_change.gap]``). Raises ``ValueError`` naming the key."""
    settings = base if base is not None else ModeSettings()
    for name, values in overrides.items():
        if isinstance(values, Mapping) and "time_weight_g_per_s" in values:
            raise ValueError(
                f"controller.modes.{name}.time_weight_g_per_s: set controller.time_weight_g_per_s instead "
                "(one time weight for the DP and every mode)"
            )
    return _override(settings, overrides, "controller.modes") if overrides else settings


@dataclass(frozen=True)
class ModeDeps:
    """What a mode is built from."""

    params: ControllerParams
    vehicle: VehicleParams
    reference: SpeedReference
    """The Eco-Cruise profile."""
    fuel_model: FuelModel
    """The model the modes that price fuel use (Pass-at-Green, Eco-Departure, Eco-Stop)."""
    settings: ModeSettings = field(default_factory=ModeSettings)


MODES: Mapping[str, Callable[[ModeDeps], Mode]] = MappingProxyType(
    {
        EcoCruise.name: lambda d: EcoCruise(d.reference, d.params, d.settings.eco_cruise),
        PassAtGreen.name: lambda d: PassAtGreen(
            d.params, d.vehicle, d.reference, pag=d.settings.pass_at_green, fuel_model=d.fuel_model
        ),
        EcoApproach.name: lambda d: EcoApproach(d.params, d.vehicle, d.settings.eco_approach),
        EcoDeparture.name: lambda d: EcoDeparture(
            d.params, d.vehicle, d.reference, departure=d.settings.eco_departure, fuel_model=d.fuel_model
        ),
        EcoStop.name: lambda d: EcoStop(
            d.params, d.vehicle, stop=d.settings.eco_stop, fuel_model=d.fuel_model
        ),
        TransitionMode.name: lambda d: TransitionMode(d.settings.transition),
        AccMode.name: lambda d: AccMode(d.params, d.vehicle, d.settings.acc, reference=d.reference),
        CaccMode.name: lambda d: CaccMode(d.params, d.vehicle, d.settings.cacc, reference=d.reference),
        EcoCaccMode.name: lambda d: EcoCaccMode(
            d.params, d.vehicle, d.settings.eco_cacc, reference=d.reference
        ),
        LeaderMonitor.name: lambda d: LeaderMonitor(d.params, d.settings.leader_monitor),
        LaneChangeMode.name: lambda d: LaneChangeMode(
            d.params, d.vehicle, d.settings.lane_change, reference=d.reference
        ),
    }
)
"""Every mode's builder by registry name."""


def build_mode(name: str, deps: ModeDeps) -> Mode:
    """A new mode by registry name (a clear error for an unknown name)."""
    try:
        builder = MODES[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(MODES), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ValueError(f"unknown mode {name!r}{hint} (known: {', '.join(MODES)})") from None
    return builder(deps)
