"""The closed loop: scenario + case + backend + seed -> trace and summary.

The runner is the only place where a backend, the controller and the vehicle meet. Each control step it reads the
backend's ground truth, turns it into the controller's :class:`Observation` (through the V2X layer, see
:mod:`ecodrive.sim.observe`), asks the controller for a command, integrates ecodrive's own longitudinal dynamics
with the powertrain limits, and imposes the resulting speed in the backend.

The controller runs every ``[controller] control_period_s`` (a whole number k of simulation steps, 1 by default):
in between, its last acceleration target is held (a lane change is requested only on the step that decided it)
while ecodrive's dynamics still integrate, and the trace still records, every simulation step.

A backend that fails (raises anything but a ``SimulationError``) fails the run with a
``SimulationError`` naming the backend, the call, the time and the ego's position.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import pandas as pd

from ecodrive.atomic import write_json
from ecodrive.cases import Case, GlosaOptions
from ecodrive.control.controller import ControllerConfig, HighLevelController, ModeLogEntry
from ecodrive.control.mandatory import MandatoryStop
from ecodrive.control.modes.registry import ModeSettings, settings_from_overrides
from ecodrive.control.types import Command, ControllerParams
from ecodrive.defaults import STOPPED_SPEED_MPS
from ecodrive.errors import ScenarioError, SimulationError, UsageError
from ecodrive.report.metrics import summarise
from ecodrive.report.trace import Trace
from ecodrive.route import Route
from ecodrive.scenario import Scenario, control_steps
from ecodrive.sim.backend import Backend, EgoControl, EgoView, RunSpec
from ecodrive.sim.observe import CAMERA_RANGE_M, ObservationBuilder
from ecodrive.sim.record import trace_row
from ecodrive.sim.v2x import SpatFaults, V2VChannel, V2VChannelParams
from ecodrive.vehicle import dynamics
from ecodrive.vehicle.fuel import DEFAULT_FUEL_MODEL, FuelModel, get_fuel_model
from ecodrive.vehicle.params import VehicleParams, vehicle_from_spec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

END_TOLERANCE_M = 1.0
"""The run ends when the ego has stopped within this distance of the route's end (or left the network) [m]."""
MAX_WAIT_FOR_ENTRY_S = 900.0
"""A run fails if the ego has not entered the network this long after its departure time [s]."""
MAX_TRIP_S = 3600.0
"""A run fails if the ego has not finished this long after entering [s]."""

T = TypeVar("T")


@dataclass
class RunResult:
    """The outcome of one run."""

    summary: dict[str, Any]
    trace: Trace
    mode_log: list[ModeLogEntry] = field(default_factory=list)
    departures: list[tuple[str, float]] = field(default_factory=list)
    route: Route | None = field(default=None, compare=False, repr=False)
    """The route the run drove (its signals and STOP signs are drawn by :meth:`plot`)."""

    def write(self, out_dir: str | Path) -> None:
        """Write ``summary.json`` and ``trajectory.csv`` (atomically) into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        self.trace.to_csv(out / "trajectory.csv")
        write_json(out / "summary.json", self.summary)

    def to_pandas(self) -> pd.DataFrame:
        """The trace as a DataFrame (the columns of ``trajectory.csv``), as ``self.trace.to_pandas()``."""
        return self.trace.to_pandas()

    def plot(self, path: str | Path | None = None) -> Figure:
        """The run's figure (:func:`ecodrive.report.run_figure.run_figure`): speed, reference and speed limit
        against distance and time, the signals and STOP signs, the signal states and the active mode. With
        ``path``, also written there as a PNG (atomically). Returns the matplotlib Figure."""
        from ecodrive.report.run_figure import plot_run, run_title

        return plot_run(self.to_pandas(), self.route, path, title=run_title(self.summary))


def controller_params(scenario: Scenario, vehicle: VehicleParams, step_length_s: float) -> ControllerParams:
    """The controller parameters a scenario asks for."""
    c = scenario.controller
    return ControllerParams(
        control_period_s=c.control_period_s,
        comfort_accel_mps2=c.comfort_accel_mps2,
        comfort_decel_mps2=c.comfort_decel_mps2,
        jerk_limit_mps3=c.jerk_limit_mps3,
        stop_sign_wait_s=scenario.ego.stop_sign_wait_s,
        max_brake_decel_mps2=vehicle.max_brake_decel_mps2,
        time_weight_g_per_s=c.time_weight_g_per_s,
    )


def eco_cruise_profile(
    scenario: Scenario, route: Route, vehicle: VehicleParams, *, stop_at_signals: bool, s_start_m: float = 0.0
) -> Any:
    """The Eco-Cruise DP profile for a scenario (stops at STOP signs; at signals too for the paper's case 1)."""
    from ecodrive.optimize import DPConfig, solve_eco_cruise

    cfg = DPConfig.from_controller_spec(scenario.controller)
    fuel = get_fuel_model(scenario.controller.fuel_model, vehicle)
    return solve_eco_cruise(
        route,
        vehicle,
        fuel,
        cfg,
        stop_at_signals=stop_at_signals,
        stop_at_stop_signs=True,
        s_start_m=s_start_m,
    )


def make_backend(name: str) -> Backend:
    """A backend by name: ``"sumo"`` or ``"kinematic"``."""
    if name == "kinematic":
        from ecodrive.sim.kinematic import KinematicBackend

        return KinematicBackend()
    if name == "sumo":
        from ecodrive.sim.sumo.backend import SumoBackend

        return SumoBackend()
    raise UsageError(f"unknown backend {name!r} (known: sumo, kinematic)")


def scenario_mode_settings(scenario: Scenario) -> ModeSettings:
    """The modes' parameters a scenario asks for (``[controller.modes.NAME]``); ``ScenarioError`` naming the key
    when one is not valid."""
    try:
        return settings_from_overrides(scenario.controller.modes)
    except ValueError as exc:
        key, _, reason = str(exc).partition(": ")
        raise ScenarioError(scenario.name, key, reason) from None


def build_controller(
    case: Case,
    scenario: Scenario,
    route: Route,
    vehicle: VehicleParams,
    params: ControllerParams,
    s_start_m: float = 0.0,
    mode_settings: ModeSettings | None = None,
) -> HighLevelController:
    """The high-level controller a case asks for, with its Eco-Cruise profile.

    Case 1's profile stops at every signal and STOP sign and the controller only waits there; with V2I the profile
    stops at STOP signs (the paper: Eco-Cruise "drives in a fuel economic manner around STOP signs") and the V2I
    modes handle signals and signs.
    """
    profile = eco_cruise_profile(
        scenario, route, vehicle, stop_at_signals=case.stop_at_all_signals, s_start_m=s_start_m
    )
    stops: list[MandatoryStop] = []
    if not case.v2i:
        stops += [MandatoryStop(s.id, s.position_m, "stop_sign") for s in route.stop_signs]
        if case.stop_at_all_signals:
            stops += [MandatoryStop(s.id, s.position_m, "signal") for s in route.signals]
    stops.append(MandatoryStop("end", route.length_m, "end"))
    stops.sort(key=lambda x: x.position_m)
    config = ControllerConfig(
        stop_at_all_signals=case.stop_at_all_signals,
        v2i=case.v2i,
        car_following=case.car_following,
        lane_change=case.lane_change,
    )
    fuel = get_fuel_model(scenario.controller.fuel_model, vehicle)
    # the controller gives every mode that prices time the scenario's time weight (params)
    return HighLevelController(
        profile, params, vehicle, fuel, config=config, stops=tuple(stops), settings=mode_settings
    )


def _where(view: EgoView | None) -> str:
    """Where a run is, for an error message ("" before the first reading)."""
    return "" if view is None else f" after t = {view.t_s:.1f} s, s = {view.s_m:.1f} m"


def _backend_call(be: Backend, what: str, view: EgoView | None, fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)``; an exception other than ``SimulationError`` becomes one that names the backend, the
    call and where the run was (the last view)."""
    try:
        return fn(*args)
    except SimulationError:
        raise
    except Exception as exc:
        raise SimulationError(
            f"the {be.name} backend failed ({what}{_where(view)}): {type(exc).__name__}: {exc}"
        ) from exc


def run_case(
    scenario: Scenario,
    case: Case,
    *,
    backend: str | Backend = "sumo",
    seed: int | None = None,
    no_traffic: bool = False,
    gui: bool = False,
    work_dir: Path | None = None,
    fuel_model: str = DEFAULT_FUEL_MODEL,
    v2v_channel: V2VChannelParams | None = None,
    spat_faults: SpatFaults | None = None,
    glosa: GlosaOptions | None = None,
    camera_range_m: float = CAMERA_RANGE_M,
    mode_settings: ModeSettings | None = None,
) -> RunResult:
    """Run one case on one scenario and return its trace and summary.

    ``glosa`` overrides the GLOSA options of a case that uses SUMO's GLOSA device; ``v2v_channel`` and
    ``spat_faults`` set the V2X channel's latency, loss and SPaT faults (default: 100 ms latency, no loss);
    ``camera_range_m`` the range of the camera that reads the next light; ``mode_settings`` the parameters of the
    controller's modes (the scenario's time weight applies to every mode that prices time). Raises ``SimulationError`` when the
    backend fails (whatever it raises) or the run cannot complete.
    """
    if glosa is not None and case.glosa is None:
        raise UsageError(f"case {case.name!r} does not use SUMO's GLOSA device")
    if mode_settings is None:
        mode_settings = scenario_mode_settings(scenario)
    route = Route.from_scenario(scenario)
    vehicle = vehicle_from_spec(scenario.vehicle.preset, dict(scenario.vehicle.model_extra or {}))
    with_traffic = case.with_traffic and scenario.traffic is not None and not no_traffic
    be = make_backend(backend) if isinstance(backend, str) else backend
    if be.name == "kinematic" and with_traffic:
        raise UsageError(
            f"case {case.name!r} runs with traffic, which the kinematic backend does not simulate: "
            "use --backend sumo or --no-traffic"
        )
    if be.name == "kinematic" and case.driver == "sumo":
        raise UsageError(f"case {case.name!r} is driven by SUMO's own driver model: use --backend sumo")
    run_seed = seed if seed is not None else scenario.default_seed()
    spec = RunSpec(
        scenario=scenario,
        route=route,
        vehicle=vehicle,
        seed=run_seed,
        with_traffic=with_traffic,
        ego_driver=case.driver,
        ego_car_follow_model=case.sumo_car_follow_model,
        glosa=glosa or case.glosa,
        read_neighbours=case.driver == "ecodrive" and case.lane_change,
        gui=gui,
        work_dir=work_dir,
        max_time_s=scenario.ego.depart_s + MAX_WAIT_FOR_ENTRY_S + MAX_TRIP_S,
    )
    dt = spec.step_length_s
    steps_per_control = control_steps(scenario.controller.control_period_s, dt)
    if steps_per_control is None:
        raise UsageError(
            f"the control period {scenario.controller.control_period_s:g} s is not a whole number of "
            f"simulation steps of {dt:g} s"
        )
    params = controller_params(scenario, vehicle, dt)
    fuel: FuelModel = get_fuel_model(fuel_model, vehicle)
    controller: HighLevelController | None = None
    channel = V2VChannel(v2v_channel or V2VChannelParams(), seed=run_seed)
    observer = ObservationBuilder(
        route, params, channel, spat_faults, seed=run_seed, camera_range_m=camera_range_m
    )
    trace = Trace()
    collisions: set[tuple[str, str]] = set()
    spat_untrusted_steps = 0
    # the fuel model's compiled rate with its parameters, called directly once per step (what rate_g_s does
    # for one operating point)
    fuel_rate, fuel_p = fuel.jit_rate, fuel.jit_params()
    sin, cos = math.sin, math.cos
    end_m = route.length_m - END_TOLERANCE_M
    last: EgoView | None = None  # the latest view: where the run is, for error messages
    failed = True
    try:
        _backend_call(be, "start", None, be.start, spec)
        a_prev = 0.0
        t_enter: float | None = None
        entered_steps = 0  # steps since the ego entered: the controller runs on every steps_per_control-th
        cmd: Command | None = None  # the controller's latest command, held until it runs again
        while True:
            view = _backend_call(be, "read", last, be.read)
            last = view
            for collider, victim, _kind in view.collisions:
                collisions.add((collider, victim))
            if view.arrived:
                break
            if not view.entered:
                if t_enter is None and view.t_s > scenario.ego.depart_s + MAX_WAIT_FOR_ENTRY_S:
                    raise SimulationError(
                        f"the ego could not enter the network within {MAX_WAIT_FOR_ENTRY_S:g} s"
                    )
                _backend_call(be, "advance", view, be.advance)
                continue
            if t_enter is None:
                t_enter = view.t_s
                if case.driver == "ecodrive":
                    # the Eco-Cruise profile starts where the ego enters (its rear on the route's start)
                    controller = build_controller(
                        case,
                        scenario,
                        route,
                        vehicle,
                        params,
                        s_start_m=view.s_m,
                        mode_settings=mode_settings,
                    )
            if view.t_s - t_enter > MAX_TRIP_S:
                raise SimulationError(
                    f"the ego did not finish the route within {MAX_TRIP_S:g} s (stuck at s = {view.s_m:.1f} m)"
                )
            if view.s_m >= end_m and view.speed_mps < STOPPED_SPEED_MPS:
                break
            grade = route.grade_at(view.s_m)
            obs = None
            override = False
            if controller is not None:
                lane_change = 0
                if cmd is None or entered_steps % steps_per_control == 0:
                    obs = observer.build(view)
                    cmd = controller.step(obs)
                    lane_change = cmd.lane_change  # requested on the control steps, 0 on the held ones
                else:
                    observer.broadcast(view)  # the lead broadcasts every simulation step
                # between two control steps the acceleration target is held; the dynamics integrate every step
                _, v_new, a = dynamics.step(vehicle, view.s_m, view.speed_mps, cmd.accel_mps2, grade, dt)
                control = EgoControl(v_new, a, lane_change, cmd.cross_junction)
                _backend_call(be, "apply", view, be.apply, control)
                mode = cmd.mode
                v_ref = cmd.v_ref_mps
                override = cmd.safety_override
                spat_untrusted_steps += int(cmd.spat_untrusted)
                v_mid = 0.5 * (view.speed_mps + v_new)
            else:
                _backend_call(be, "apply", view, be.apply, None)
                a = view.accel_mps2
                mode = "sumo-driver"
                v_ref = math.nan
                v_mid = view.speed_mps
            rate = float(fuel_rate(float(v_mid), float(a), sin(grade), cos(grade), fuel_p))
            trace.append(trace_row(view, route, mode, a, a_prev, dt, rate, v_ref, obs, override))
            a_prev = a
            entered_steps += 1
            _backend_call(be, "advance", view, be.advance)
        departures = _backend_call(be, "departures", last, be.departures)
        failed = False
    finally:
        if failed:
            # the run's own error is the one to report, not a failure to close a backend that already broke
            with contextlib.suppress(Exception):
                be.close()
        else:
            _backend_call(be, "close", last, be.close)
    if len(trace) == 0:
        raise SimulationError("the run recorded no step: the ego never drove in the network")
    summary = summarise(
        trace=trace.to_pandas(),
        route=route,
        case=case.name,
        scenario=scenario.name,
        seed=run_seed,
        backend=be.name,
        collisions=collisions,
        dt_s=dt,
        has_hbefa=be.name == "sumo",
        fuel_density_g_per_l=vehicle.fuel_density_g_per_l,
    )
    summary["case_number"] = case.number
    summary["with_traffic"] = with_traffic
    summary["fuel_model"] = fuel.name
    log = list(controller.log) if controller is not None else []
    summary["mode_changes"] = len(log)
    summary["spat_untrusted_time_s"] = round(spat_untrusted_steps * dt, 3)
    summary["v2v_messages_sent"] = channel.sent_count
    summary["v2v_messages_lost"] = channel.lost_count
    if spec.glosa is not None:
        summary["glosa_range_m"] = spec.glosa.range_m
        summary["glosa_min_speed_mps"] = spec.glosa.min_speed_mps
    return RunResult(summary=summary, trace=trace, mode_log=log, departures=departures, route=route)
