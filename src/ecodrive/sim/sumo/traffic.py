"""The background traffic of a SUMO run as the backend tracks it: who entered when, who is still in the network,
what each vehicle is (length, V2V, erratic) and the speed perturbations of the erratic drivers.

An erratic driver's speed factor changes at the times :func:`ecodrive.sim.sumo.demand.speed_perturbations` draws
from the run's seed, the vehicle's id and its *scheduled* departure (not the time SUMO managed to insert it), so
that the same vehicle behaves the same whatever the ego does.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterator
from typing import Any

from ecodrive.sim.backend import EGO_ID, OtherVehicle
from ecodrive.sim.sumo import demand as dm


class TrafficTracker:
    """The background vehicles of one run (create one per run).

    ``scheduled`` maps a vehicle id to its scheduled departure [s]; ``seed`` and ``demand_options`` are the
    run's (they draw the perturbations).
    """

    def __init__(
        self,
        seed: int = 0,
        demand_options: dm.DemandOptions | None = None,
        scheduled: dict[str, float] | None = None,
    ) -> None:
        self.seed = seed
        """The run's seed."""
        self.demand_options = demand_options if demand_options is not None else dm.DemandOptions()
        """The run's demand options."""
        self.scheduled = scheduled if scheduled is not None else {}
        """Vehicle id -> scheduled departure [s]."""
        self.departures: list[tuple[str, float]] = []
        """(vehicle id, departure time [s]) of every vehicle that entered, in order."""
        self._vtype_of: dict[str, str] = {}
        self._present: set[str] = set()
        self._perturb: list[tuple[float, int, str, float, Iterator[tuple[float, float]]]] = []
        self._seq = itertools.count()
        self._static_of: dict[str, tuple[float, bool, bool]] = {}
        """Vehicle id -> (length [m], V2V, erratic): fixed for a vehicle's life, read once."""

    def departed(self, veh: Any, vid: str) -> None:
        """A vehicle entered the network (``veh`` is SUMO's vehicle domain)."""
        depart = float(veh.getDeparture(vid))
        self.departures.append((vid, depart))
        self._present.add(vid)
        vtype = veh.getTypeID(vid)
        self._vtype_of[vid] = vtype
        info = dm.TRAFFIC_VTYPES.get(vtype)
        if info is not None and info.erratic:
            scheduled = self.scheduled.get(vid, depart)
            it = dm.speed_perturbations(self.seed, vid, scheduled, self.demand_options)
            self._push_perturbation(vid, it)

    def arrived(self, vid: str) -> None:
        """A vehicle left the network."""
        self._present.discard(vid)

    def perturb(self, veh: Any, t_s: float) -> None:
        """Apply the speed factors due by ``t_s`` to the vehicles still in the network."""
        while self._perturb and self._perturb[0][0] <= t_s + 1e-9:
            _t, _k, vid, factor, it = heapq.heappop(self._perturb)
            if vid in self._present:
                veh.setSpeedFactor(vid, factor)
                self._push_perturbation(vid, it)

    def _push_perturbation(self, vid: str, it: Iterator[tuple[float, float]]) -> None:
        nxt = next(it, None)
        if nxt is not None:
            heapq.heappush(self._perturb, (nxt[0], next(self._seq), vid, nxt[1], it))

    def static(self, veh: Any, vid: str) -> tuple[float, bool, bool]:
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

    def neighbour(
        self, veh: Any, mode: int, x_ego_m: float, ego_len_m: float, rng_m: float
    ) -> OtherVehicle | None:
        """The nearest vehicle within range of SUMO's ``getNeighbors(ego, mode)`` (bit 0: right, else left;
        bit 1: leaders, else followers), the ego's front at ``x_ego_m``."""
        best: OtherVehicle | None = None
        for vid, _dist in veh.getNeighbors(EGO_ID, mode):
            other = self.other(veh, vid, x_ego_m, ego_len_m, ahead=bool(mode & 2))
            if other.gap_m <= rng_m and (best is None or other.gap_m < best.gap_m):
                best = other
        return best

    def other(self, veh: Any, vid: str, x_ego_m: float, ego_len_m: float, ahead: bool) -> OtherVehicle:
        """Another vehicle seen from the ego: the horizontal gap from the ego's front to its rear (``ahead``) or
        from its front to the ego's rear."""
        length, v2v, _erratic = self.static(veh, vid)
        x = float(veh.getPosition(vid)[0])
        gap = (x - length) - x_ego_m if ahead else (x_ego_m - ego_len_m) - x
        return OtherVehicle(
            id=vid,
            gap_m=gap,
            speed_mps=float(veh.getSpeed(vid)),
            accel_mps2=float(veh.getAcceleration(vid)),
            v2v=v2v,
        )
