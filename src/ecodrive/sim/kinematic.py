"""The built-in kinematic backend: the ego alone on the Route, signals from the scenario's fixed timing.

No traffic and no SUMO: the ego's state is exactly what the runner integrates (ecodrive's own longitudinal
dynamics), so runs are fast, exact and deterministic. It serves every run without traffic.
"""

from __future__ import annotations

import math

from ecodrive.control.types import SignalProgram
from ecodrive.errors import SimulationError
from ecodrive.sim.backend import EgoControl, EgoView, RunSpec, SignalView

SUMO_POSITION_EPS_M = 0.1
"""SUMO's POSITION_EPS: a vehicle departing at "base" has its front this far past its own length [m]."""


class KinematicBackend:
    """A road with signals and STOP signs and one vehicle: the ego."""

    name = "kinematic"

    def __init__(self) -> None:
        self._spec: RunSpec | None = None
        self._t_s = 0.0
        self._s_m = 0.0
        self._v_mps = 0.0
        self._a_mps2 = 0.0
        self._lane = 0
        self._next: EgoControl | None = None
        self._arrived = False
        self._programs: tuple[SignalProgram, ...] = ()

    def start(self, spec: RunSpec) -> None:
        if spec.with_traffic:
            raise SimulationError(
                "the kinematic backend runs the ego alone: use the sumo backend for traffic"
            )
        if spec.ego_driver != "ecodrive":
            raise SimulationError(
                "the kinematic backend has no driver model of its own: use the sumo backend"
            )
        self._spec = spec
        # as in SUMO, which inserts a vehicle during the step that starts at its departure time, the ego is
        # first seen one step after it
        self._t_s = round(float(spec.scenario.ego.depart_s) + spec.step_length_s, 9)
        # the ego enters with its rear just past the route's start, exactly as SUMO's departPos "base" places it
        # (front at the vehicle's length plus SUMO's POSITION_EPS of 0.1 m), so both backends drive the same trip
        self._s_m = float(spec.vehicle.length_m) + SUMO_POSITION_EPS_M
        self._v_mps = 0.0
        self._a_mps2 = 0.0
        self._lane = min(spec.scenario.ego.lane_index, spec.route.lanes_per_direction - 1)
        self._next = None
        self._arrived = False
        self._programs = tuple(
            SignalProgram(sig.cycle_s, sig.green_s, sig.yellow_s, sig.offset_s) for sig in spec.route.signals
        )

    def _require(self) -> RunSpec:
        if self._spec is None:
            raise SimulationError("kinematic backend used before start()")
        return self._spec

    def read(self) -> EgoView:
        spec = self._require()
        signals = tuple(
            SignalView(
                signal_id=sig.id,
                distance_m=sig.position_m - self._s_m,
                state=sig.state_at(self._t_s),
                next_switch_s=self._t_s + sig.time_to_switch_s(self._t_s),
                program=program,
            )
            for sig, program in zip(spec.route.signals, self._programs, strict=True)
            if sig.position_m - self._s_m > -1e-9
        )
        return EgoView(
            t_s=self._t_s,
            entered=True,
            arrived=self._arrived,
            s_m=self._s_m,
            speed_mps=self._v_mps,
            accel_mps2=self._a_mps2,
            lane_index=self._lane,
            signals=signals,
            junction_clear=True,
        )

    def apply(self, control: EgoControl | None) -> None:
        if control is None:
            raise SimulationError("the kinematic backend cannot drive the ego itself")
        self._next = control

    def advance(self) -> None:
        spec = self._require()
        dt = spec.step_length_s
        ctl = self._next or EgoControl(speed_mps=self._v_mps, accel_mps2=0.0)
        v_new = max(0.0, ctl.speed_mps)
        # positions along the route are horizontal (as in SUMO, whose vehicles move along the sloped lane): on a
        # grade the ego covers its speed along the slope and cos(grade) of it horizontally
        cos_g = math.cos(spec.route.grade_at(self._s_m))
        self._s_m += 0.5 * (self._v_mps + v_new) * dt * cos_g
        self._a_mps2 = (v_new - self._v_mps) / dt
        self._v_mps = v_new
        if ctl.lane_change:
            self._lane = min(max(self._lane + ctl.lane_change, 0), spec.route.lanes_per_direction - 1)
        self._t_s = round(self._t_s + dt, 9)
        self._next = None
        if self._s_m >= spec.route.length_m:
            self._arrived = True

    def departures(self) -> list[tuple[str, float]]:
        return []

    def close(self) -> None:
        self._spec = None
