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
traci. The pieces: :mod:`~ecodrive.sim.sumo.inputs` builds a run's files and command line,
:mod:`~ecodrive.sim.sumo.connect` starts SUMO, :mod:`~ecodrive.sim.sumo.signals` reads the junctions ahead and
:mod:`~ecodrive.sim.sumo.traffic` tracks the background vehicles.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from ecodrive.errors import SimulationError
from ecodrive.sim.backend import EGO_ID, EgoControl, EgoView, OtherVehicle, RunSpec
from ecodrive.sim.sumo import connect, inputs
from ecodrive.sim.sumo import demand as dm
from ecodrive.sim.sumo.binaries import find_binary
from ecodrive.sim.sumo.netgen import NetgenOptions, SumoNetwork
from ecodrive.sim.sumo.signals import SignalReader, junction_clear
from ecodrive.sim.sumo.traffic import TrafficTracker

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
        self._traffic = TrafficTracker()
        self._collisions: tuple[tuple[str, str, str], ...] = ()
        self._signal_reader = SignalReader({})
        self._stop_edges: dict[str, str] = {}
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
        net, files, self._scheduled = inputs.run_files(
            spec, self.netgen_options, self.demand_options, self.bin_dir
        )
        return net, files

    def traffic_demand(self, spec: RunSpec, net: SumoNetwork) -> dm.TrafficDemand:
        """The background traffic of a run (``spec.scenario.traffic`` must be set)."""
        return inputs.traffic_demand(spec, net, self.demand_options)

    def command(self, spec: RunSpec) -> tuple[SumoNetwork, list[str]]:
        """The network and the SUMO command line of a run (its inputs are built or taken from the cache)."""
        binary = find_binary("sumo-gui" if spec.gui else "sumo", self.bin_dir)
        net, route_files = self.files_for(spec)
        return net, inputs.sumo_command(spec, binary, net, route_files, self.extra_sumo_args)

    def start(self, spec: RunSpec) -> None:
        """Build (or load from cache) the network and demand, and start SUMO. Raises ``SimulationError``."""
        self.close()
        self._reset_run_state()
        net, args = self.command(spec)
        self.sumo_args = args
        self._spec, self._net = spec, net
        self._stop_edges = {i.east_in: i.id for i in net.intersections if i.kind == "stop"}
        self._signal_reader = SignalReader({i.id: i.position_m for i in net.intersections}, gui=spec.gui)
        self._traffic = TrafficTracker(spec.seed, self.demand_options, self._scheduled)
        inputs.preflight(args, net, self.bin_dir, remember=not self.extra_sumo_args)
        if spec.gui or self.use_traci:
            started = connect.start_traci(args, label=f"ecodrive-{id(self)}")
        else:
            started = connect.start_libsumo(args)
        self._conn, self._tc, self._recoverable = started.conn, started.constants, started.recoverable
        missing = set(spec.scenario.signal_ids()) - set(
            self._call(lambda c: c.trafficlight.getIDList(), "TLS ids")
        )
        if missing:
            self.close()
            raise SimulationError(
                f"the SUMO network lacks the signals {sorted(missing)}: delete {net.folder}"
            )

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
            self._traffic.departed(veh, vid)
        for vid in sim.getArrivedIDList():
            if vid == EGO_ID:
                self._ego_in = False
                self._ego_arrived = True
            else:
                self._traffic.arrived(vid)
        self._traffic.perturb(veh, self._t_s)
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
            length, v2v, erratic = self._traffic.static(veh, vid)
            gap = (float(veh.getPosition(vid)[0]) - length) - x_m
            if gap <= rng:
                lead = OtherVehicle(vid, gap, float(veh.getSpeed(vid)), float(veh.getAcceleration(vid)), v2v)
                extra["lead_erratic"] = float(erratic)
        if spec.read_neighbours and not road.startswith(":"):
            n_lanes = self.network.lanes_per_direction
            left = lane + 1 < n_lanes
            right = lane > 0
            left_follower = self._traffic.neighbour(veh, 0, x_m, ego_len, rng) if left else None
            right_follower = self._traffic.neighbour(veh, 1, x_m, ego_len, rng) if right else None
            left_leader = self._traffic.neighbour(veh, 2, x_m, ego_len, rng) if left else None
            right_leader = self._traffic.neighbour(veh, 3, x_m, ego_len, rng) if right else None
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
            signals=self._signal_reader.views(c, veh.getNextTLS(EGO_ID), x_m, self._t_s),
            junction_clear=road not in self._stop_edges or junction_clear(c, waiting_s),
            fuel_rate_hbefa_g_s=fuel_mg_s / 1000.0,
            collisions=self._collisions,
            lane_changing=self._lc_target is not None,
            extra=extra,
        )

    # --- traffic -------------------------------------------------------------------------------------------

    def departures(self) -> list[tuple[str, float]]:
        """(vehicle id, departure time [s]) of every background vehicle that entered so far, in order."""
        return list(self._traffic.departures)
