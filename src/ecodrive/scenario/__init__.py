"""Scenario files: TOML -> validated, frozen objects.

:mod:`~ecodrive.scenario.model` holds the schema (:class:`Scenario` and its tables), :mod:`~ecodrive.scenario.load`
the loading and the checks across tables. Every error is a :class:`~ecodrive.errors.ScenarioError` that names the
file, the key (a dotted path such as ``route.signals[2].green_s``) and the reason; the keys and their meaning are
documented in ``docs/scenarios.md``.
"""

from ecodrive.scenario.load import builtin_scenarios, control_steps, load_scenario, scenario_from_dict
from ecodrive.scenario.model import (
    DEFAULT_CONTROL_PERIOD_S,
    MAX_GRADE,
    MAX_SPEED_LIMIT_MPS,
    MIN_INTERSECTION_SPACING_M,
    PERIOD_TOLERANCE_S,
    SIMULATION_STEP_S,
    ControllerSpec,
    EgoSpec,
    RouteSpec,
    Scenario,
    SegmentSpec,
    SignalSpec,
    StopSignSpec,
    TrafficSpec,
    VehicleSpec,
)

__all__ = [
    "DEFAULT_CONTROL_PERIOD_S",
    "MAX_GRADE",
    "MAX_SPEED_LIMIT_MPS",
    "MIN_INTERSECTION_SPACING_M",
    "PERIOD_TOLERANCE_S",
    "SIMULATION_STEP_S",
    "ControllerSpec",
    "EgoSpec",
    "RouteSpec",
    "Scenario",
    "SegmentSpec",
    "SignalSpec",
    "StopSignSpec",
    "TrafficSpec",
    "VehicleSpec",
    "builtin_scenarios",
    "control_steps",
    "load_scenario",
    "scenario_from_dict",
]
