"""A small point-mass closed loop for the V2I modes: dt 0.1 s, the ego integrating the recommended
acceleration through ecodrive.vehicle.dynamics.step, a Signal from ecodrive.route as ground truth, SPaT
messages built from it.

The loop stands in for the high-level controller with the paper's V2I sequence (Figure 6): Pass-at-Green while
a pass is feasible, else Eco-Approach; after a stop at red, Eco-Departure once the light is green; after the
line the ego holds its speed. At a STOP sign: Eco-Stop, then Eco-Departure once it is ready.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ecodrive.control.modes.eco_approach import EcoApproach
from ecodrive.control.modes.eco_departure import EcoDeparture
from ecodrive.control.modes.eco_stop import EcoStop
from ecodrive.control.modes.pass_at_green import PassAtGreen
from ecodrive.control.types import (
    ControllerParams,
    Decision,
    Observation,
    SignalProgram,
    SpatMessage,
    StopSignAhead,
)
from ecodrive.route import Signal
from ecodrive.vehicle.dynamics import step
from ecodrive.vehicle.params import VehicleParams

DT_S = 0.1
"""Control period and integration step of the loop [s]."""


@dataclass(frozen=True)
class ConstantReference:
    """A flat Eco-Cruise reference: the same speed everywhere."""

    speed_mps: float

    def speed_at(self, s_m: float) -> float:
        """Reference speed [m/s]."""
        return self.speed_mps

    def accel_at(self, s_m: float) -> float:
        """Reference acceleration [m/s^2]."""
        return 0.0


@dataclass
class Trace:
    """Per-step rows of a closed-loop run (the state at the start of each step and the command applied)."""

    t_s: list[float] = field(default_factory=list)
    s_m: list[float] = field(default_factory=list)
    v_mps: list[float] = field(default_factory=list)
    a_cmd_mps2: list[float] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    reason: list[str] = field(default_factory=list)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t, s, v, a) as arrays."""
        return np.array(self.t_s), np.array(self.s_m), np.array(self.v_mps), np.array(self.a_cmd_mps2)

    def crossing_time_s(self, line_m: float) -> float | None:
        """Time the front reaches ``line_m`` (interpolated), or ``None`` if it never does."""
        t, s, _, _ = self.arrays()
        idx = np.flatnonzero(s >= line_m)
        if len(idx) == 0:
            return None
        k = int(idx[0])
        if k == 0:
            return float(t[0])
        return float(t[k - 1] + (line_m - s[k - 1]) / (s[k] - s[k - 1]) * (t[k] - t[k - 1]))

    def modes_used(self) -> set[str]:
        """Names of the modes that drove the ego."""
        return set(self.mode)


def spat_message(signal: Signal, t_s: float, distance_m: float, with_program: bool = True) -> SpatMessage:
    """The SPaT message of a fixed-time signal at ``t_s`` for an ego ``distance_m`` before its line (with or
    without the broadcast program)."""
    end = t_s + signal.time_to_switch_s(t_s)
    prog = (
        SignalProgram(signal.cycle_s, signal.green_s, signal.yellow_s, signal.offset_s)
        if with_program
        else None
    )
    return SpatMessage(signal.id, distance_m, signal.state_at(t_s), end, end, prog, t_s)


def observation(
    t_s: float,
    s_m: float,
    v_mps: float,
    a_mps2: float,
    speed_limit_mps: float,
    spat: tuple[SpatMessage, ...] = (),
    stop_sign: StopSignAhead | None = None,
) -> Observation:
    """An observation of the ego on a flat single-lane road."""
    return Observation(
        t_s=t_s,
        s_m=s_m,
        speed_mps=v_mps,
        accel_mps2=a_mps2,
        lane_index=0,
        n_lanes=1,
        speed_limit_mps=speed_limit_mps,
        spat=spat,
        next_stop_sign=stop_sign,
    )


def run_signal(
    signal: Signal,
    v0_mps: float,
    *,
    s0_m: float = 0.0,
    t0_s: float = 0.0,
    speed_limit_mps: float = 20.0,
    reference_mps: float | None = None,
    params: ControllerParams | None = None,
    vehicle: VehicleParams | None = None,
    pag: PassAtGreen | None = None,
    approach: EcoApproach | None = None,
    after_line_m: float = 20.0,
    t_max_s: float = 240.0,
    spat_range_m: float | None = None,
    with_program: bool = True,
    a0_mps2: float = 0.0,
) -> Trace:
    """Drive from ``s0_m`` at ``v0_mps`` through ``signal`` until the front is ``after_line_m`` past its
    line."""
    params = params or ControllerParams()
    vehicle = vehicle or VehicleParams()
    ref = ConstantReference(reference_mps if reference_mps is not None else min(v0_mps, speed_limit_mps))
    pag = pag or PassAtGreen(params, vehicle, ref)
    approach = approach or EcoApproach(params, vehicle)
    departure = EcoDeparture(params, vehicle, ref)
    for m in (pag, approach, departure):
        m.reset()
    spat_range = params.spat_range_m if spat_range_m is None else spat_range_m
    trace = Trace()
    t, s, v, a = t0_s, s0_m, v0_mps, a0_mps2
    a_cmd = a0_mps2
    departing = False
    n_steps = round(t_max_s / DT_S)
    for _ in range(n_steps):
        d = signal.position_m - s
        if s >= signal.position_m + after_line_m:
            break
        spat = (spat_message(signal, t, d, with_program),) if 0.0 < d <= spat_range else ()
        obs = observation(t, s, v, a, speed_limit_mps, spat)
        rec: Decision
        if departing:
            rec, mode = departure.decide(obs), departure.name
        elif d <= 0.0 or not spat:
            rec, mode = (
                Decision(speed_mps=v, accel_mps2=settle_accel(a_cmd, params), reason="no signal ahead"),
                "hold",
            )
        elif approach.stopped_at_line(obs) and spat[0].state == "G":
            departing = True
            rec, mode = departure.decide(obs), departure.name
        else:
            rec, mode = pag.decide(obs), pag.name
            if not rec.applies:
                rec, mode = approach.decide(obs), approach.name
        trace.t_s.append(t)
        trace.s_m.append(s)
        trace.v_mps.append(v)
        trace.a_cmd_mps2.append(rec.accel_mps2)
        trace.mode.append(mode)
        trace.reason.append(rec.reason)
        a_cmd = rec.accel_mps2
        s, v, a = step(vehicle, s, v, a_cmd, 0.0, DT_S)
        t += DT_S
    trace.t_s.append(t)
    trace.s_m.append(s)
    trace.v_mps.append(v)
    return trace


def settle_accel(a_mps2: float, params: ControllerParams) -> float:
    """The acceleration one period later on its way to zero at the jerk limit (the loop's way of holding the
    speed once no mode drives)."""
    step_mps2 = params.jerk_limit_mps3 * DT_S
    return a_mps2 - max(min(a_mps2, step_mps2), -step_mps2)


def cruise_accel(v_mps: float, v_ref_mps: float, a_prev_mps2: float, params: ControllerParams) -> float:
    """A plain cruise control standing in for Eco-Cruise: speed error x 0.5 1/s within the comfort limits,
    changed by at most the jerk limit per period."""
    a = min(max(0.5 * (v_ref_mps - v_mps), -params.comfort_decel_mps2), params.comfort_accel_mps2)
    step_mps2 = params.jerk_limit_mps3 * DT_S
    return min(max(a, a_prev_mps2 - step_mps2), a_prev_mps2 + step_mps2)


def run_stop_sign(
    line_m: float,
    v0_mps: float,
    *,
    s0_m: float = 0.0,
    speed_limit_mps: float = 15.0,
    params: ControllerParams | None = None,
    vehicle: VehicleParams | None = None,
    after_line_m: float = 30.0,
    t_max_s: float = 200.0,
    eco_stop: EcoStop | None = None,
) -> tuple[Trace, EcoStop]:
    """Drive to a STOP sign at ``line_m``: cruise, Eco-Stop, the wait, then Eco-Departure, until
    ``after_line_m`` past it."""
    params = params or ControllerParams()
    vehicle = vehicle or VehicleParams()
    ref = ConstantReference(speed_limit_mps)
    eco_stop = eco_stop or EcoStop(params, vehicle)
    eco_stop.reset()
    departure = EcoDeparture(params, vehicle, ref)
    trace = Trace()
    t, s, v, a = 0.0, s0_m, v0_mps, 0.0
    a_cmd = 0.0
    departing = False
    for _ in range(round(t_max_s / DT_S)):
        d = line_m - s
        if s >= line_m + after_line_m:
            break
        sign = StopSignAhead("stop1", d) if d >= -eco_stop.sp.stopped_zone_m else None
        obs = observation(t, s, v, a, speed_limit_mps, stop_sign=sign)
        rec: Decision
        if departing:
            rec, mode = departure.decide(obs), departure.name
        else:
            rec, mode = eco_stop.decide(obs), eco_stop.name
            if not rec.applies:
                if rec.finished:
                    departing = True
                    rec, mode = departure.decide(obs), departure.name
                else:
                    a_c = cruise_accel(v, speed_limit_mps, a_cmd, params)
                    rec, mode = Decision(speed_mps=speed_limit_mps, accel_mps2=a_c, reason="cruise"), "cruise"
        trace.t_s.append(t)
        trace.s_m.append(s)
        trace.v_mps.append(v)
        trace.a_cmd_mps2.append(rec.accel_mps2)
        trace.mode.append(mode)
        trace.reason.append(rec.reason)
        a_cmd = rec.accel_mps2
        s, v, a = step(vehicle, s, v, a_cmd, 0.0, DT_S)
        t += DT_S
    trace.t_s.append(t)
    trace.s_m.append(s)
    trace.v_mps.append(v)
    return trace, eco_stop


def red_light_violations(trace: Trace, signal: Signal, vehicle_length_m: float) -> list[str]:
    """Ways the run broke the light: the front entering on red, or entering on yellow without the rear
    clearing before red."""
    out = []
    t_front = trace.crossing_time_s(signal.position_m)
    if t_front is None:
        return out
    state = signal.state_at(t_front)
    if state == "R":
        out.append(f"front entered on red at t = {t_front:.2f} s")
    elif state == "Y":
        t_rear = trace.crossing_time_s(signal.position_m + vehicle_length_m)
        if t_rear is not None and signal.state_at(t_rear) == "R":
            out.append(
                f"entered on yellow at t = {t_front:.2f} s but the rear cleared only on red at {t_rear:.2f} s"
            )
    return out


def standstill_positions(trace: Trace, stop_speed_mps: float = 0.1) -> np.ndarray:
    """Front positions at every step where the ego stood (nearly) still [m]."""
    _, s, v, _ = trace.arrays()
    return s[v < stop_speed_mps]
