"""SumoBackend: the :class:`~ecodrive.sim.backend.Backend` protocol over Eclipse SUMO.

SUMO runs in this process through libsumo (one simulation per process), or as a separate process over traci
when ``RunSpec.gui`` opens ``sumo-gui`` (or with ``SumoBackend(use_traci=True)``). Per-step reads of the ego
go through subscriptions.

Every SUMO option that matters is explicit, SUMO's defaults being a trap here: step length
``RunSpec.step_length_s``; the ballistic position update (``x += (v_old + v_new) / 2 dt``, as ecodrive's own
integration); collisions checked on lanes and in junctions, with no safety margin, and only warned about
(reported, the vehicles stay: nothing teleports and no trip is silently corrupted); no teleporting of stuck
vehicles; the run's seed; one random stream per lane (``--thread-rngs``), so that the random driver behaviour
of traffic that never meets the ego does not change with the ego. Before libsumo loads a run, the ``sumo``
program loads its inputs once (``--end 0``): a broken input is reported with SUMO's own message instead of
crashing the process.

When ecodrive drives the ego, SUMO's checks are off for it (speed mode 32) and it never changes lanes by
itself (lane-change mode 0): :meth:`SumoBackend.apply` imposes the speed at the end of the next step and
commands lane changes, so a collision is a real failure of the controller, detected and reported in
``EgoView.collisions``. At an all-way stop, ``EgoControl.cross_junction`` hands the crossing to SUMO's
right-of-way logic (speed mode 31) until the ego is on the edge after the junction. ``apply(None)`` gives the
ego back to SUMO's driver model.

Positions. The arterial runs along x, so the ego's route position ``s_m`` is the x of its front bumper, and
gaps to other vehicles and distances to stop lines are horizontal like it. SUMO's own distances run along the
3-D lanes: longer by less than 0.1 % on grades up to 4 %. The ego enters at SUMO's "base" position: its front
0.1 m past its length, ``s_m`` = 5.0 m for a 4.9 m car.

SUMO is imported lazily (inside :meth:`SumoBackend.start`): importing this module needs neither libsumo nor
traci.
"""

from __future__ import annotations

import contextlib
import hashlib
import heapq
import itertools
import json
import math
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TypeVar

from ecodrive.atomic import write_json
from ecodrive.control.types import SignalProgram, SignalState
from ecodrive.errors import SimulationError
from ecodrive.sim.backend import EGO_ID, EgoControl, EgoView, OtherVehicle, RunSpec, SignalView
from ecodrive.sim.sumo import demand as dm
from ecodrive.sim.sumo.binaries import INSTALL_HINT, find_binary, run_tool
from ecodrive.sim.sumo.netgen import NetgenOptions, SumoNetwork, build_network, default_cache_root

T = TypeVar("T")

SPEED_MODE_ECODRIVE = 32
"""SUMO speed mode with every safety check off: ``setSpeed`` is obeyed literally."""
SPEED_MODE_SUMO = 31
"""SUMO's default speed mode (safe speed, acceleration limits, right of way, red lights)."""
LANE_CHANGE_MODE_ECODRIVE = 0
"""SUMO lane-change mode: no lane change of its own; TraCI requests are executed without safety checks."""
LANE_CHANGE_MODE_SUMO = 1621
"""SUMO's default lane-change mode."""
LANE_CHANGE_REQUEST_S = 2.0
"""How long a commanded lane change stays requested [s] (SUMO changes lanes instantly, at the next step)."""

_SIGNAL_STATE: dict[str, SignalState] = {
    "G": "G", "g": "G", "O": "G", "o": "G",
    "y": "Y", "Y": "Y",
    "r": "R", "R": "R", "u": "R", "s": "R",
}  # fmt: skip
"""SUMO link state -> the ego's signal state (``u`` is red-yellow, ``s`` a right-on-red stop: both red)."""


@dataclass(frozen=True)
class _LinkProgram:
    """A TLS program seen from one link: phase durations and the link's state in each."""

    durations_s: tuple[float, ...]
    """Duration of each phase [s]."""
    states: tuple[SignalState, ...]
    """The link's state in each phase."""
    program: SignalProgram | None
    """The program as green/yellow/red and offset, when it is one such cycle."""


class SumoBackend:
    """Eclipse SUMO as an ecodrive backend. The constructor only stores options; :meth:`start` builds and
    runs.

    ``bin_dir`` is the folder of SUMO's programs (default: ``$ECODRIVE_SUMO_BIN_DIR``, then the installed
    package); ``extra_sumo_args`` are appended to SUMO's command line; ``use_traci`` runs SUMO over traci
    without the GUI.
    """

    name = "sumo"

    def __init__(
        self,
        bin_dir: Path | None = None,
        netgen_options: NetgenOptions | None = None,
        demand_options: dm.DemandOptions | None = None,
        extra_sumo_args: tuple[str, ...] = (),
        use_traci: bool = False,
    ) -> None:
        self.bin_dir = bin_dir
        """Folder of SUMO's programs (``None``: ``$ECODRIVE_SUMO_BIN_DIR``, then the installed package)."""
        self.netgen_options = netgen_options if netgen_options is not None else NetgenOptions()
        """Network generation choices."""
        self.demand_options = demand_options if demand_options is not None else dm.DemandOptions()
        """Background traffic choices."""
        self.extra_sumo_args = extra_sumo_args
        """More SUMO options, appended last (e.g. ``("--fcd-output", "fcd.xml")``)."""
        self.use_traci = use_traci
        """Run SUMO over traci even without the GUI (a separate process: slower, several runs per process)."""
        self._conn: Any = None
        self._tc: Any = None
        self._recoverable: tuple[type[BaseException], ...] = ()
        self._spec: RunSpec | None = None
        self._net: SumoNetwork | None = None
        self.sumo_args: list[str] = []
        """The SUMO command line of the current run."""
        self._reset_run_state()

    def _reset_run_state(self) -> None:
        self._t_s = 0.0
        self._ego_in = False
        self._ego_arrived = False
        self._controlled = False
        self._crossing_from: str | None = None
        self._lc_target: int | None = None
        self._lc_until_s = -math.inf
        self._departures: list[tuple[str, float]] = []
        self._vtype_of: dict[str, str] = {}
        self._present: set[str] = set()
        self._perturb: list[tuple[float, int, str, float, Iterator[tuple[float, float]]]] = []
        self._seq = itertools.count()
        self._collisions: tuple[tuple[str, str, str], ...] = ()
        self._link_programs: dict[tuple[str, int], _LinkProgram] = {}
        self._signal_memo: dict[tuple[Any, ...], tuple[str, SignalState, float, SignalProgram | None]] = {}
        """(tls, link, state char, next switch, phase, switch pending) -> (id, state, end of state, program)."""
        self._tls_timing: dict[str, tuple[float, Any, Any]] = {}
        """TLS id -> (next switch [s], SUMO's next switch and phase) of a fixed-time TLS, valid until then."""
        self._tls_fixed: dict[str, bool] = {}
        """TLS id -> whether it runs a fixed-time program."""
        self._static_of: dict[str, tuple[float, bool, bool]] = {}
        """Vehicle id -> (length [m], V2V, erratic): fixed for a vehicle's life, read once."""
        self._stop_edges: dict[str, str] = {}
        self._stop_line_m: dict[str, float] = {}
        self._scheduled: dict[str, float] = {}
        self._last_view: EgoView | None = None

    # --- lifecycle ------------------------------------------------------------------------------------------

    @property
    def network(self) -> SumoNetwork:
        """The network of the current run."""
        if self._net is None:
            raise SimulationError("SumoBackend: start() has not been called")
        return self._net

    def files_for(self, spec: RunSpec) -> tuple[SumoNetwork, list[Path]]:
        """The network (built or from the cache) and the route files of a run (written unless cached)."""
        if spec.step_length_s <= 0 or spec.step_length_s > 1.0:
            raise SimulationError(f"step_length_s = {spec.step_length_s:g} s must be in (0, 1] s")
        root = Path(spec.work_dir) if spec.work_dir is not None else default_cache_root()
        net = build_network(spec.scenario, root, self.netgen_options, self.bin_dir)
        files: list[Path] = []
        sc = spec.scenario
        if spec.with_traffic and sc.traffic is not None:
            key = {
                "seed": spec.seed,
                "horizon": dm.round_up_horizon_s(spec.max_time_s),
                "ego": [sc.ego.depart_s, sc.ego.lane_index],
                "options": asdict(self.demand_options),
            }
            path = net.folder / f"traffic-{_digest(key)}.rou.xml"
            # the scheduled departures (the perturbation times depend on them) are cached beside the route
            # file: drawing the whole demand again only to learn them took about 0.1 s a run
            departs = path.with_name(path.name.removesuffix(".rou.xml") + ".departs.json")
            scheduled = _read_departs(departs) if path.is_file() else None
            if scheduled is None:
                demand = self.traffic_demand(spec, net)
                scheduled = {v.id: v.depart_s for v in demand.vehicles}
                if not path.is_file():
                    dm.write_traffic(demand, path)
                with contextlib.suppress(OSError):  # a read-only cache still runs, it only draws again
                    write_json(departs, scheduled)
            self._scheduled = scheduled
            files.append(path)
        ego = dm.ego_setup(sc, spec.vehicle, spec.ego_driver == "sumo", spec.ego_car_follow_model)
        path = net.folder / f"ego-{_digest(asdict(ego))}.rou.xml"
        if not path.is_file():
            dm.write_ego(ego, net, path)
        files.append(path)
        return net, files

    def traffic_demand(self, spec: RunSpec, net: SumoNetwork) -> dm.TrafficDemand:
        """The background traffic of a run (``spec.scenario.traffic`` must be set)."""
        sc = spec.scenario
        assert sc.traffic is not None
        return dm.generate_traffic(
            sc.traffic,
            net,
            spec.seed,
            dm.round_up_horizon_s(spec.max_time_s),
            ego_depart_s=sc.ego.depart_s,
            ego_lane=sc.ego.lane_index,
            options=self.demand_options,
        )

    def command(self, spec: RunSpec) -> tuple[SumoNetwork, list[str]]:
        """The network and the SUMO command line of a run (its inputs are built or taken from the cache)."""
        binary = find_binary("sumo-gui" if spec.gui else "sumo", self.bin_dir)
        net, route_files = self.files_for(spec)
        args = [
            str(binary),
            "--net-file", str(net.net_file),
            "--route-files", ",".join(str(p) for p in route_files),
            "--begin", "0",
            "--step-length", f"{spec.step_length_s:g}",
            "--step-method.ballistic", "true",
            "--collision.action", "warn",
            "--collision.check-junctions", "true",
            "--collision.mingap-factor", "0",
            "--time-to-teleport", "-1",
            "--seed", str(spec.seed),
            "--thread-rngs", str(_rng_count(net.lane_count)),
            "--xml-validation", "never",
            "--no-step-log", "true",
            "--no-warnings", "true",
            "--duration-log.disable", "true",
        ]  # fmt: skip
        if spec.glosa is not None and spec.ego_driver == "sumo":
            args += [
                "--device.glosa.explicit", EGO_ID,
                "--device.glosa.range", f"{spec.glosa.range_m:g}",
                "--device.glosa.min-speed", f"{spec.glosa.min_speed_mps:g}",
            ]  # fmt: skip
        if spec.gui:
            args += ["--start", "true", "--quit-on-end", "true"]
        args += list(self.extra_sumo_args)
        return net, args

    def start(self, spec: RunSpec) -> None:
        """Build (or load from cache) the network and demand, and start SUMO. Raises ``SimulationError``."""
        self.close()
        self._reset_run_state()
        net, args = self.command(spec)
        self.sumo_args = args
        self._spec, self._net = spec, net
        self._stop_edges = {i.east_in: i.id for i in net.intersections if i.kind == "stop"}
        self._stop_line_m = {i.id: i.position_m for i in net.intersections}
        self._preflight(args, net)
        if spec.gui or self.use_traci:
            self._start_traci(args)
        else:
            self._start_libsumo(args)
        missing = set(spec.scenario.signal_ids()) - set(
            self._call(lambda c: c.trafficlight.getIDList(), "TLS ids")
        )
        if missing:
            self.close()
            raise SimulationError(
                f"the SUMO network lacks the signals {sorted(missing)}: delete {net.folder}"
            )

    def _preflight(self, args: list[str], net: SumoNetwork) -> None:
        """Load the run's inputs once with the ``sumo`` program (``--end 0``) so that a broken input is
        reported with SUMO's own message: libsumo may crash the whole process on a file it cannot load.

        Inputs that passed are remembered (a marker in the network's folder, keyed by the command line and
        the size and modification time of every input file) and not loaded twice; with extra SUMO options,
        which may name more inputs, the check always runs."""
        marker = None if self.extra_sumo_args else _checked_marker(args, net)
        if marker is not None and marker.is_file():
            return
        exe = find_binary("sumo", self.bin_dir)
        try:
            run_tool(
                [str(exe), *args[1:], "--end", "0"], "checking the SUMO inputs", cwd=net.folder, timeout_s=120
            )
        except SimulationError as exc:
            raise SimulationError(
                f"{exc}\n(inputs in {net.folder}; delete that folder to rebuild the network and demand)"
            ) from None
        if marker is not None:
            with contextlib.suppress(OSError):
                marker.touch()

    def _start_libsumo(self, args: list[str]) -> None:
        try:
            import libsumo
            import traci.constants as tc
        except ImportError as exc:
            raise SimulationError(f"libsumo is not available ({exc}): {INSTALL_HINT}") from None
        if libsumo.simulation.isLoaded():
            raise SimulationError(
                "libsumo already runs a simulation in this process (one per process): close() the other "
                "SumoBackend first, or run each simulation in its own process"
            )
        self._tc = tc
        self._recoverable = (libsumo.TraCIException,)
        try:
            libsumo.start(args)
        except Exception as exc:
            raise SimulationError(f"SUMO failed to start: {exc}\ncommand: {' '.join(args)}") from None
        self._conn = libsumo

    def _start_traci(self, args: list[str]) -> None:
        try:
            import traci
            import traci.constants as tc
            from traci.exceptions import TraCIException
        except ImportError as exc:
            raise SimulationError(f"traci is not available ({exc}): {INSTALL_HINT}") from None
        label = f"ecodrive-{id(self)}"
        self._tc = tc
        self._recoverable = (TraCIException,)
        try:
            traci.start(args, label=label)
        except Exception as exc:
            raise SimulationError(f"SUMO (traci) failed to start: {exc}\ncommand: {' '.join(args)}") from None
        self._conn = traci.getConnection(label)

    def close(self) -> None:
        """Stop SUMO and release it (idempotent)."""
        conn, self._conn = self._conn, None
        if conn is not None:
            with contextlib.suppress(Exception):  # closing a connection that already died is fine
                conn.close()

    def __enter__(self) -> SumoBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- calls into SUMO ---------------------------------------------------------------------------------

    def _call(self, fn: Callable[[Any], T], what: str) -> T:
        """Run ``fn(connection)``; a SUMO failure becomes a :class:`SimulationError` (a fatal one closes)."""
        if self._conn is None:
            raise SimulationError(f"SumoBackend: cannot {what}: the simulation is not running (call start())")
        try:
            return fn(self._conn)
        except SimulationError:
            raise
        except Exception as exc:
            fatal = not isinstance(exc, self._recoverable)
            if fatal:
                self.close()
            raise SimulationError(
                f"SUMO failed ({what}) at t = {self._t_s:.1f} s: {type(exc).__name__}: {exc}"
                + (" - the simulation was closed" if fatal else "")
            ) from None

    # --- stepping ------------------------------------------------------------------------------------------

    def advance(self) -> None:
        """Advance one step and record departures, arrivals and collisions. Raises ``SimulationError``."""
        self._call(lambda c: c.simulationStep(), "advance the simulation")
        self._call(self._after_step, "read the step's events")

    def _after_step(self, c: Any) -> None:
        sim, veh = c.simulation, c.vehicle
        self._t_s = float(sim.getTime())
        for vid in sim.getDepartedIDList():
            if vid == EGO_ID:
                self._on_ego_entered(c)
                continue
            depart = float(veh.getDeparture(vid))
            self._departures.append((vid, depart))
            self._present.add(vid)
            vtype = veh.getTypeID(vid)
            self._vtype_of[vid] = vtype
            info = dm.TRAFFIC_VTYPES.get(vtype)
            if info is not None and info.erratic:
                assert self._spec is not None
                scheduled = self._scheduled_depart(vid, depart)
                it = dm.speed_perturbations(self._spec.seed, vid, scheduled, self.demand_options)
                self._push_perturbation(vid, it)
        for vid in sim.getArrivedIDList():
            if vid == EGO_ID:
                self._ego_in = False
                self._ego_arrived = True
            else:
                self._present.discard(vid)
        while self._perturb and self._perturb[0][0] <= self._t_s + 1e-9:
            _t, _k, vid, factor, it = heapq.heappop(self._perturb)
            if vid in self._present:
                veh.setSpeedFactor(vid, factor)
                self._push_perturbation(vid, it)
        collisions = []
        for col in sim.getCollisions():
            if EGO_ID in (col.collider, col.victim):
                collisions.append((str(col.collider), str(col.victim), str(col.type)))
        self._collisions = tuple(collisions)
        if self._crossing_from is not None and self._ego_in:
            road = veh.getRoadID(EGO_ID)
            if road and not road.startswith(":") and road != self._crossing_from:
                self._crossing_from = None
                if self._controlled:
                    veh.setSpeedMode(EGO_ID, SPEED_MODE_ECODRIVE)

    def _scheduled_depart(self, vid: str, actual_s: float) -> float:
        """A vehicle's scheduled departure (perturbation times depend on it, not on insertion delays)."""
        return self._scheduled.get(vid, actual_s)

    def _push_perturbation(self, vid: str, it: Iterator[tuple[float, float]]) -> None:
        nxt = next(it, None)
        if nxt is not None:
            heapq.heappush(self._perturb, (nxt[0], next(self._seq), vid, nxt[1], it))

    def _on_ego_entered(self, c: Any) -> None:
        assert self._spec is not None
        tc = self._tc
        self._ego_in = True
        c.vehicle.subscribe(
            EGO_ID,
            [
                tc.VAR_POSITION, tc.VAR_SPEED, tc.VAR_ACCELERATION, tc.VAR_LANE_INDEX, tc.VAR_ROAD_ID,
                tc.VAR_FUELCONSUMPTION, tc.VAR_SLOPE, tc.VAR_DISTANCE, tc.VAR_WAITING_TIME,
            ],
        )  # fmt: skip
        c.vehicle.subscribeLeader(EGO_ID, self._spec.sensor_range_m + 10.0)
        if self._spec.ego_driver == "ecodrive":
            self._take_control(c)

    def _take_control(self, c: Any) -> None:
        c.vehicle.setSpeedMode(EGO_ID, SPEED_MODE_SUMO if self._crossing_from else SPEED_MODE_ECODRIVE)
        c.vehicle.setLaneChangeMode(EGO_ID, LANE_CHANGE_MODE_ECODRIVE)
        self._controlled = True

    # --- control -------------------------------------------------------------------------------------------

    def apply(self, control: EgoControl | None) -> None:
        """Impose the ego's speed for the next step (and a lane change); ``None`` leaves the ego to SUMO.

        A control takes the ego over (speed mode 32, lane-change mode 0), also from SUMO's driver; ``None``
        hands it back (SUMO's default modes). Before the ego enters and after it left, this does nothing.
        """
        if not self._ego_in:
            return
        self._call(lambda c: self._apply(c, control), "control the ego")

    def _apply(self, c: Any, control: EgoControl | None) -> None:
        veh = c.vehicle
        if control is None:
            if self._controlled:
                veh.setSpeed(EGO_ID, -1.0)
                veh.setSpeedMode(EGO_ID, SPEED_MODE_SUMO)
                veh.setLaneChangeMode(EGO_ID, LANE_CHANGE_MODE_SUMO)
                self._controlled = False
            return
        if not self._controlled:
            self._take_control(c)
        if control.cross_junction and self._crossing_from is None:
            road = veh.getRoadID(EGO_ID)
            if road in self._stop_edges:
                self._crossing_from = road
                veh.setSpeedMode(EGO_ID, SPEED_MODE_SUMO)
        speed = control.speed_mps
        if not math.isfinite(speed):
            raise SimulationError(f"EgoControl.speed_mps = {speed!r} is not a finite number")
        veh.setSpeed(EGO_ID, max(0.0, speed))
        if control.lane_change != 0:
            lane = int(veh.getLaneIndex(EGO_ID))
            target = lane + (1 if control.lane_change > 0 else -1)
            road = veh.getRoadID(EGO_ID)
            n_lanes = self.network.lanes_per_direction
            if 0 <= target < n_lanes and not road.startswith(":") and self._lc_target is None:
                veh.changeLane(EGO_ID, target, LANE_CHANGE_REQUEST_S)
                self._lc_target = target
                self._lc_until_s = self._t_s + LANE_CHANGE_REQUEST_S

    # --- reading -------------------------------------------------------------------------------------------

    def read(self) -> EgoView:
        """The ego and what is around it now."""
        if self._conn is None:
            raise SimulationError("SumoBackend: cannot read: the simulation is not running (call start())")
        if self._ego_arrived:
            return EgoView(
                t_s=self._t_s,
                entered=True,
                arrived=True,
                s_m=self.network.length_m,
                collisions=self._collisions,
            )
        if not self._ego_in:
            return EgoView(t_s=self._t_s, entered=False, arrived=False)
        view = self._call(self._read, "read the ego")
        self._last_view = view
        return view

    def _read(self, c: Any) -> EgoView:
        spec = self._spec
        assert spec is not None
        tc, veh = self._tc, c.vehicle
        sub = veh.getSubscriptionResults(EGO_ID)
        if sub and tc.VAR_POSITION in sub:
            x_m = float(sub[tc.VAR_POSITION][0])
            lane = int(sub[tc.VAR_LANE_INDEX])
            road = str(sub[tc.VAR_ROAD_ID])
            speed = float(sub[tc.VAR_SPEED])
            accel = float(sub[tc.VAR_ACCELERATION])
            waiting_s = float(sub[tc.VAR_WAITING_TIME])
            fuel_mg_s = float(sub[tc.VAR_FUELCONSUMPTION])
            slope_deg = float(sub[tc.VAR_SLOPE])
            distance_m = float(sub[tc.VAR_DISTANCE])
            leader = sub.get(tc.VAR_LEADER)
        else:
            x_m = float(veh.getPosition(EGO_ID)[0])
            lane = int(veh.getLaneIndex(EGO_ID))
            road = str(veh.getRoadID(EGO_ID))
            speed = float(veh.getSpeed(EGO_ID))
            accel = float(veh.getAcceleration(EGO_ID))
            waiting_s = float(veh.getWaitingTime(EGO_ID))
            fuel_mg_s = float(veh.getFuelConsumption(EGO_ID))
            slope_deg = float(veh.getSlope(EGO_ID))
            distance_m = float(veh.getDistance(EGO_ID))
            leader = veh.getLeader(EGO_ID, spec.sensor_range_m + 10.0)
        ego_len = spec.vehicle.length_m
        rng = spec.sensor_range_m
        extra: dict[str, float] = {
            "slope_deg": slope_deg,
            "sumo_distance_m": distance_m,
            "waiting_s": waiting_s,
        }
        lead = None
        if leader and leader[0]:
            vid = leader[0]
            length, v2v, erratic = self._static(veh, vid)
            gap = (float(veh.getPosition(vid)[0]) - length) - x_m
            if gap <= rng:
                lead = OtherVehicle(vid, gap, float(veh.getSpeed(vid)), float(veh.getAcceleration(vid)), v2v)
                extra["lead_erratic"] = float(erratic)
        if spec.read_neighbours and not road.startswith(":"):
            n_lanes = self.network.lanes_per_direction
            left = lane + 1 < n_lanes
            right = lane > 0
            left_follower = self._neighbour(veh, 0, x_m, ego_len, rng) if left else None
            right_follower = self._neighbour(veh, 1, x_m, ego_len, rng) if right else None
            left_leader = self._neighbour(veh, 2, x_m, ego_len, rng) if left else None
            right_leader = self._neighbour(veh, 3, x_m, ego_len, rng) if right else None
        else:
            left_follower = right_follower = left_leader = right_leader = None
        if self._lc_target is not None and (lane == self._lc_target or self._t_s > self._lc_until_s):
            self._lc_target = None
        return EgoView(
            t_s=self._t_s,
            entered=True,
            arrived=False,
            s_m=x_m,
            speed_mps=speed,
            accel_mps2=accel,
            lane_index=lane,
            lead=lead,
            left_leader=left_leader,
            left_follower=left_follower,
            right_leader=right_leader,
            right_follower=right_follower,
            signals=self._signals(c, veh.getNextTLS(EGO_ID), x_m),
            junction_clear=self._junction_clear(c, road, waiting_s),
            fuel_rate_hbefa_g_s=fuel_mg_s / 1000.0,
            collisions=self._collisions,
            lane_changing=self._lc_target is not None,
            extra=extra,
        )

    def _static(self, veh: Any, vid: str) -> tuple[float, bool, bool]:
        """(length [m], V2V, erratic) of a vehicle, read from SUMO once."""
        got = self._static_of.get(vid)
        if got is None:
            info = dm.TRAFFIC_VTYPES.get(self._vtype_of.get(vid) or veh.getTypeID(vid))
            got = (
                float(veh.getLength(vid)),
                bool(info.v2v) if info is not None else False,
                bool(info is not None and info.erratic),
            )
            self._static_of[vid] = got
        return got

    def _neighbour(
        self, veh: Any, mode: int, x_ego_m: float, ego_len_m: float, rng_m: float
    ) -> OtherVehicle | None:
        """The nearest vehicle within range of SUMO's ``getNeighbors(ego, mode)`` (bit 0: right, else left;
        bit 1: leaders, else followers)."""
        best: OtherVehicle | None = None
        for vid, _dist in veh.getNeighbors(EGO_ID, mode):
            other = self._other(veh, vid, x_ego_m, ego_len_m, ahead=bool(mode & 2))
            if other.gap_m <= rng_m and (best is None or other.gap_m < best.gap_m):
                best = other
        return best

    def _other(self, veh: Any, vid: str, x_ego_m: float, ego_len_m: float, ahead: bool) -> OtherVehicle:
        length, v2v, _erratic = self._static(veh, vid)
        x = float(veh.getPosition(vid)[0])
        gap = (x - length) - x_ego_m if ahead else (x_ego_m - ego_len_m) - x
        return OtherVehicle(
            id=vid,
            gap_m=gap,
            speed_mps=float(veh.getSpeed(vid)),
            accel_mps2=float(veh.getAcceleration(vid)),
            v2v=v2v,
        )

    def _signals(self, c: Any, next_tls: Any, x_m: float) -> tuple[SignalView, ...]:
        """The signals ahead (SUMO's ``getNextTLS``); distances are horizontal, like ``s_m``."""
        out = []
        tls = c.trafficlight
        memo = self._signal_memo
        t_s = self._t_s
        timing = self._tls_timing
        for tls_id, link_index, dist, state_char in next_tls:
            known = timing.get(tls_id)
            if known is not None and t_s + 1e-6 < known[0]:
                raw_switch, raw_phase = known[1], known[2]
            else:
                raw_switch = tls.getNextSwitch(tls_id)
                raw_phase = tls.getPhase(tls_id)
                if self._fixed_time(c, tls_id):
                    # a fixed-time program keeps its phase and next switch until that switch
                    timing[tls_id] = (float(raw_switch), raw_switch, raw_phase)
            # what follows depends on the time only through whether the switch is pending now
            key = (tls_id, link_index, state_char, raw_switch, raw_phase, float(raw_switch) <= t_s + 1e-6)
            got = memo.get(key)
            if got is None:
                got = memo[key] = self._signal_state(c, tls_id, link_index, state_char, raw_switch, raw_phase)
            sid, state, next_switch, program = got
            stop_line = self._stop_line_m.get(sid)
            distance = stop_line - x_m if stop_line is not None else float(dist)
            out.append(SignalView(sid, distance, state, next_switch, program))
        return tuple(out)

    def _signal_state(
        self, c: Any, tls_id: Any, link_index: Any, state_char: str, raw_switch: Any, raw_phase: Any
    ) -> tuple[str, SignalState, float, SignalProgram | None]:
        """(signal id, state, absolute end of the state, program) of one link of a TLS now."""
        state = _SIGNAL_STATE.get(state_char, "R")
        prog = self._link_program(c, tls_id, int(link_index))
        next_switch = float(raw_switch)
        phase = int(raw_phase)
        n = len(prog.durations_s)
        if n and next_switch <= self._t_s + 1e-6:
            # SUMO switches a light at the start of the step that begins at the switch time: the state the ego
            # meets over the next step is already the next phase's (so the view equals Signal.state_at(t)).
            phase = (phase + 1) % n
            state = prog.states[phase]
            next_switch += prog.durations_s[phase]
        if n and prog.states[phase % n] == state:
            for k in range(1, n):
                if prog.states[(phase + k) % n] != state:
                    break
                next_switch += prog.durations_s[(phase + k) % n]
        return str(tls_id), state, next_switch, prog.program

    def _fixed_time(self, c: Any, tls_id: str) -> bool:
        """Whether a TLS runs a fixed-time ("static") program (not in the GUI, where a user may change it)."""
        fixed = self._tls_fixed.get(tls_id)
        if fixed is None:
            tls = c.trafficlight
            program_id = tls.getProgram(tls_id)
            logics = [lg for lg in tls.getAllProgramLogics(tls_id) if lg.programID == program_id]
            spec = self._spec
            fixed = bool(logics) and int(logics[0].type) == 0 and spec is not None and not spec.gui
            self._tls_fixed[tls_id] = fixed
        return fixed

    def _link_program(self, c: Any, tls_id: str, link_index: int) -> _LinkProgram:
        """The active program of a TLS for one link, from SUMO's own definition (cached, being static)."""
        key = (tls_id, link_index)
        if key in self._link_programs:
            return self._link_programs[key]
        tls = c.trafficlight
        program_id = tls.getProgram(tls_id)
        logics = [lg for lg in tls.getAllProgramLogics(tls_id) if lg.programID == program_id]
        if not logics:
            prog = _LinkProgram((), (), None)
        else:
            phases = logics[0].phases
            durations = tuple(float(p.duration) for p in phases)
            states: tuple[SignalState, ...] = tuple(
                _SIGNAL_STATE.get(p.state[link_index], "R") for p in phases
            )
            prog = _LinkProgram(durations, states, self._program(c, tls_id, durations, states))
        self._link_programs[key] = prog
        return prog

    def _program(
        self, c: Any, tls_id: str, durations: tuple[float, ...], states: tuple[SignalState, ...]
    ) -> SignalProgram | None:
        """The program as green, yellow, red and the time green begins (None unless it is one such cycle)."""
        n = len(durations)
        starts = [k for k in range(n) if states[k] == "G" and states[k - 1] != "G"]
        runs = sum(1 for k in range(n) if states[k] != states[k - 1])
        if len(starts) != 1 or runs > 3:
            return None
        cycle = math.fsum(durations)
        green = math.fsum(d for d, s in zip(durations, states, strict=True) if s == "G")
        yellow = math.fsum(d for d, s in zip(durations, states, strict=True) if s == "Y")
        g0 = starts[0]
        tls = c.trafficlight
        phase = int(tls.getPhase(tls_id))
        elapsed = durations[phase] - (float(tls.getNextSwitch(tls_id)) - self._t_s)
        k, since = g0, 0.0
        while k != phase:
            since += durations[k]
            k = (k + 1) % n
        offset = (self._t_s - since - elapsed) % cycle
        return SignalProgram(cycle_s=cycle, green_s=green, yellow_s=yellow, offset_s=round(offset, 6) % cycle)

    def _junction_clear(self, c: Any, road: str, waiting_s: float) -> bool:
        """On the approach to an all-way stop: whether SUMO's right of way gives the ego its turn.

        While the ego waits (SUMO counts its waiting time), the link's ``isOpen`` is SUMO's own decision (it
        includes the all-way stop's first-come-first-served order); before that, the junction is clear when no
        foe vehicle approaches it.
        """
        if road not in self._stop_edges:
            return True
        links = c.vehicle.getNextLinks(EGO_ID)
        if not links:
            return True
        _lane, _prio, is_open, has_foe, *_rest = links[0]
        if waiting_s > 0.0:
            return bool(is_open)
        return not bool(has_foe)

    # --- traffic -------------------------------------------------------------------------------------------

    def departures(self) -> list[tuple[str, float]]:
        """(vehicle id, departure time [s]) of every background vehicle that entered so far, in order."""
        return list(self._departures)


def _rng_count(lane_count: int) -> int:
    """SUMO's random streams: at least one per lane (SUMO's default 64 makes distant lanes share a stream, so
    a different ego would perturb the random driver behaviour of traffic it never meets)."""
    return max(64, 1 << math.ceil(math.log2(2 * lane_count)))


def _read_departs(path: Path) -> dict[str, float] | None:
    """The cached scheduled departures (vehicle id -> time [s]), ``None`` if missing or unreadable."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not all(isinstance(t, float | int) for t in data.values()):
        return None
    return {str(k): float(t) for k, t in data.items()}


def _checked_marker(args: list[str], net: SumoNetwork) -> Path | None:
    """The marker file of a command line whose inputs passed the check (``None`` if an input is missing)."""
    files: list[str] = []
    for flag, value in itertools.pairwise(args):
        if flag in ("--net-file", "--route-files", "--additional-files"):
            files += value.split(",")
    stats: list[tuple[str, int, int]] = []
    for name in files:
        try:
            st = Path(name).stat()
        except OSError:
            return None
        stats.append((name, st.st_size, st.st_mtime_ns))
    return net.folder / f".checked-{_digest({'args': args[1:], 'files': stats})}"


def _digest(data: object) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:12]
