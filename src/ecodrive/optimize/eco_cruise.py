"""Eco-Cruise: set up the distance-based DP of the paper's section 3.1 from a Route and solve it.

Grid. Nodes are placed at the start, the end, every segment boundary and every mandatory stop; each interval
between two of these is cut into equal stages no longer than ``ds_m`` (so ``s_k = s_start + k ds`` wherever
the route's features lie on multiples of ``ds_m``). Every stage therefore lies within one segment: its grade
is the segment's grade, and its speed limit is met if both end nodes meet it (the speed is monotone within a
stage). A node on a segment boundary obeys the lower of the two limits. Speeds are ``0, dv, 2 dv, ...`` up to
the highest limit, plus the start and end speeds when they are off that grid.

Constraints (eq. 4-11): ``v = v_start`` at ``s_start`` and ``v = v_end`` at ``s_end`` (default 0, eq. 7-8),
the speed limit at every node (eq. 9), the comfort acceleration and deceleration on every stage's constant
acceleration (the vehicle's brake limit ``max_brake_decel_mps2`` if tighter), the traction limit of eq. (10)
(tractive force needed <= ``min(max_tractive_force_n, eta_t (P_max - P_acc) / v)``, as in
:func:`ecodrive.vehicle.dynamics.max_tractive_force_n`) at the stage's highest speed, and ``v = 0`` at
mandatory stops (STOP signs; every traffic light too for the paper's case 1).

Cost: fuel [g] plus ``w x time``. The fuel of a stage is the fuel model's rate at the stage's mean speed
``(v_i + v_j) / 2`` (its speed at mid-time) and its constant acceleration, times the stage duration ``2 ds /
(v_i + v_j)``. :class:`~ecodrive.optimize.profile.SpeedProfile` reports exactly these stage values, so
``profile.cost`` equals the optimised objective. With a trip-time budget, ``w`` is found by bisection.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ecodrive.errors import InfeasibleProblem
from ecodrive.optimize import dp
from ecodrive.optimize.config import DPConfig, check_grid_size
from ecodrive.optimize.profile import SpeedProfile
from ecodrive.route import Route
from ecodrive.units import GRAVITY_MPS2
from ecodrive.vehicle.fuel import FuelModel
from ecodrive.vehicle.params import VehicleParams

_POS_TOL_M = 1e-6
"""Features closer than this are one node [m]."""
_SPEED_TOL_MPS = 1e-9
"""Speeds closer than this are one grid speed [m/s]."""


@dataclass(frozen=True, eq=False)
class EcoCruiseProblem:
    """An Eco-Cruise DP set up on a route: the node positions, their speed limits and stops, and the DP
    data."""

    route: Route
    vehicle: VehicleParams
    fuel_model: FuelModel
    config: DPConfig
    s_m: np.ndarray
    """Node positions [m]."""
    speed_limit_mps: np.ndarray
    """Speed limit at each node (the lower one on a segment boundary) [m/s]."""
    stop_positions_m: tuple[float, ...]
    """Mandatory stops inside (s_start, s_end] [m]."""
    v_start_mps: float
    """Speed at the first node [m/s]."""
    v_end_mps: float
    """Speed at the last node [m/s]."""
    dp_problem: dp.DPProblem = field(repr=False)
    """The generic DP data."""

    def solve_with_stats(
        self, time_weight_g_per_s: float | None = None
    ) -> tuple[SpeedProfile, dp.DPSolution]:
        """Solve at a time weight (default: the config's); raise :class:`InfeasibleProblem` if no path
        exists."""
        w = self.config.time_weight_g_per_s if time_weight_g_per_s is None else float(time_weight_g_per_s)
        sol = dp.solve_dp(self.dp_problem, w)
        if not sol.feasible:
            raise self._diagnose()
        v = self.dp_problem.v_grid_mps[sol.path_idx]
        return self.evaluate(v, w, label="eco-cruise"), sol

    def solve(self, time_weight_g_per_s: float | None = None) -> SpeedProfile:
        """The optimal profile at a time weight (default: the config's)."""
        return self.solve_with_stats(time_weight_g_per_s)[0]

    def solve_for_trip_time(self, trip_time_s: float) -> SpeedProfile:
        """The least-fuel profile whose trip time is at most ``trip_time_s``: bisection on the time weight
        ``w`` until the trip time lies within ``config.trip_time_tol_s`` below the budget (or the steps run
        out; the result always meets the budget). A budget above the fuel-only optimum's trip time is not
        binding."""
        if not (math.isfinite(trip_time_s) and trip_time_s > 0):
            raise ValueError(f"trip_time_s must be a positive number, got {trip_time_s!r}")
        tol = self.config.trip_time_tol_s
        steps = self.config.max_bisection_steps
        best = self.solve(0.0)
        steps -= 1
        if best.trip_time_s <= trip_time_s:
            return best
        w_lo, w_hi = 0.0, max(self.config.time_weight_g_per_s, 0.1)
        while True:
            prof = self.solve(w_hi)
            steps -= 1
            if prof.trip_time_s <= trip_time_s:
                best = prof
                break
            w_lo = w_hi
            w_hi *= 4.0
            if w_hi > 1e6 or steps <= 0:
                raise InfeasibleProblem(
                    "trip time budget",
                    float(self.s_m[-1]),
                    f"the fastest profile found takes {prof.trip_time_s:.1f} s > {trip_time_s:.1f} s",
                )
        while best.trip_time_s < trip_time_s - tol and steps > 0 and w_hi - w_lo > 1e-9 * w_hi:
            w_mid = 0.5 * (w_lo + w_hi)
            prof = self.solve(w_mid)
            steps -= 1
            if prof.trip_time_s <= trip_time_s:
                best, w_hi = prof, w_mid
            else:
                w_lo = w_mid
        return best

    def evaluate(
        self, v_nodes_mps: np.ndarray, time_weight_g_per_s: float | None = None, label: str = "evaluated"
    ) -> SpeedProfile:
        """The profile of given node speeds with the DP's own stage cost (no constraint check: see
        :meth:`violations`)."""
        w = self.config.time_weight_g_per_s if time_weight_g_per_s is None else float(time_weight_g_per_s)
        v = np.asarray(v_nodes_mps, dtype=np.float64)
        accel, dt, rate = dp.path_stages(self.dp_problem, v)
        if not np.all(np.isfinite(dt)):
            k = int(np.flatnonzero(~np.isfinite(dt))[0])
            raise ValueError(f"speed 0 at both ends of the stage starting at s = {self.s_m[k]:.1f} m")
        t = np.concatenate([[0.0], np.cumsum(dt)])
        fuel = np.concatenate([[0.0], np.cumsum(rate * dt)])
        return SpeedProfile(
            s_m=self.s_m,
            v_mps=v,
            t_s=t,
            a_mps2=np.concatenate([accel, accel[-1:]]),
            fuel_rate_g_s=np.concatenate([rate, rate[-1:]]),
            fuel_cum_g=fuel,
            stop_positions_m=self.stop_positions_m,
            time_weight_g_per_s=w,
            label=label,
        )

    def violations(self, v_nodes_mps: np.ndarray) -> list[tuple[str, float]]:
        """Constraints given node speeds break, as ``(constraint, position [m])``; empty if none."""
        out = []
        for k, what in dp.path_violations(self.dp_problem, v_nodes_mps):
            out.append((what, float(self.s_m[k])))
        return out

    def drive_at_limit(self) -> SpeedProfile:
        """The "drive at the limit" comparison profile on the same grid (see
        :func:`drive_at_limit_reference`)."""
        path, failed = dp.fastest_path(self.dp_problem)
        if failed >= 0:
            raise InfeasibleProblem(
                "drive-at-limit reference", float(self.s_m[failed]), "no admissible speed reachable greedily"
            )
        return self.evaluate(self.dp_problem.v_grid_mps[path], label="drive-at-limit")

    def _diagnose(self) -> InfeasibleProblem:
        where = dp.first_unreachable_node(self.dp_problem)
        if where is None:  # pragma: no cover - solve_dp and the reachability pass disagree
            return InfeasibleProblem("unknown", float(self.s_m[0]), "no path found")
        k = where.node
        s = float(self.s_m[k])
        cfg = self.config
        if where.cause == "traction":
            seg = int(self.route.segment_index(0.5 * (self.s_m[k - 1] + self.s_m[k])))
            grade = 100.0 * math.tan(float(self.route.segment_grade_rad[seg]))
            return InfeasibleProblem(
                "traction power limit",
                s,
                f"grade {grade:.1f} %: the car (max {self.vehicle.max_tractive_force_n:.0f} N, "
                f"{self.vehicle.max_power_w / 1000:.0f} kW) cannot keep moving",
            )
        if where.cause == "accel":
            return InfeasibleProblem(
                "comfort acceleration",
                s,
                f"no grid speed is reachable within {cfg.comfort_accel_mps2} m/s^2 over one stage "
                f"(dv {cfg.dv_mps} m/s too coarse for ds {cfg.ds_m} m)",
            )
        decel = f"the comfort deceleration {cfg.comfort_decel_mps2} m/s^2"
        if any(abs(s - p) <= _POS_TOL_M for p in self.stop_positions_m):
            return InfeasibleProblem("mandatory stop", s, f"the car cannot stop there with {decel}")
        if k == len(self.s_m) - 1:
            return InfeasibleProblem(
                "end speed",
                s,
                f"v_end = {self.v_end_mps:.2f} m/s cannot be reached within the comfort limits",
            )
        return InfeasibleProblem(
            "speed limit", s, f"the limit {self.speed_limit_mps[k]:.2f} m/s cannot be met with {decel}"
        )


def _mandatory_stops(
    route: Route, stop_at_signals: bool, stop_at_stop_signs: bool, s0: float, s1: float
) -> list[float]:
    pos = []
    if stop_at_signals:
        pos += [sig.position_m for sig in route.signals]
    if stop_at_stop_signs:
        pos += [st.position_m for st in route.stop_signs]
    # A stop at the start is already behind the car; one at the end must be met with v_end = 0.
    return sorted(p for p in pos if s0 + _POS_TOL_M < p <= s1 + _POS_TOL_M)


def _node_positions(breaks: list[float], ds_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Node positions and stage lengths: each interval cut into equal stages no longer than ``ds_m``. The
    lengths are exactly equal within an interval (not ``np.diff`` of the positions), so the kernel reuses
    their costs."""
    pieces = []
    lengths = []
    for a, b in itertools.pairwise(breaks):
        n = max(1, math.ceil((b - a) / ds_m - 1e-9))
        pieces.append(np.linspace(a, b, n + 1)[:-1])
        lengths.append(np.full(n, (b - a) / n))
    pieces.append(np.array([breaks[-1]]))
    return np.concatenate(pieces), np.concatenate(lengths)


def _node_limits(route: Route, s: np.ndarray) -> np.ndarray:
    """Speed limit at each node; the lower of the two on a segment boundary (as
    Route.speed_limit_between_mps)."""
    lim = route.segment_speed_limit_mps
    after = route.segment_index(s)
    before = np.clip(np.searchsorted(route.segment_end_m, s, side="left"), 0, len(lim) - 1)
    return np.minimum(lim[after], lim[before])


def build_problem(
    route: Route,
    vehicle: VehicleParams,
    fuel_model: FuelModel,
    config: DPConfig | None = None,
    *,
    stop_at_signals: bool = True,
    stop_at_stop_signs: bool = True,
    s_start_m: float = 0.0,
    s_end_m: float | None = None,
    v_start_mps: float = 0.0,
    v_end_mps: float = 0.0,
) -> EcoCruiseProblem:
    """Set up the Eco-Cruise DP from ``s_start_m`` to ``s_end_m`` (default: the route's end).

    ``vehicle`` gives the limits, ``fuel_model`` the cost. Raises :class:`InfeasibleProblem` for a start or
    end speed above the limit, a non-zero end speed at a stop, or a speed limit below the speed grid's first
    step.
    """
    cfg = config or DPConfig()
    s1 = route.length_m if s_end_m is None else float(s_end_m)
    s0 = float(s_start_m)
    if not (0.0 <= s0 < s1 <= route.length_m + _POS_TOL_M):
        raise ValueError(f"need 0 <= s_start_m < s_end_m <= {route.length_m} m, got {s0} and {s1}")
    for name, value in (("v_start_mps", v_start_mps), ("v_end_mps", v_end_mps)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite speed >= 0, got {value!r}")
    stops = _mandatory_stops(route, stop_at_signals, stop_at_stop_signs, s0, s1)
    if stops and abs(stops[-1] - s1) <= _POS_TOL_M and v_end_mps > 0:
        raise InfeasibleProblem(
            "mandatory stop", s1, f"the problem ends at a stop but v_end = {v_end_mps} m/s"
        )
    inner = [b for b in route.segment_end_m[:-1] if s0 + _POS_TOL_M < b < s1 - _POS_TOL_M]
    breaks = [s0]
    for b in sorted([*inner, *stops]):
        if breaks[-1] + _POS_TOL_M < b < s1 - _POS_TOL_M:  # features closer than the tolerance share a node
            breaks.append(b)
    breaks.append(s1)
    check_grid_size(s1 - s0, len(breaks), float(route.segment_speed_limit_mps.max()), cfg)
    s, stage_lengths = _node_positions(breaks, cfg.ds_m)
    limits = _node_limits(route, s)

    for which, k, value in (("start", 0, v_start_mps), ("end", len(s) - 1, v_end_mps)):
        if value > limits[k] + _SPEED_TOL_MPS:
            raise InfeasibleProblem(
                "speed limit",
                float(s[k]),
                f"{which} speed {value:.2f} m/s is above the limit {limits[k]:.2f} m/s",
            )
    n_top = math.floor(float(limits.max()) / cfg.dv_mps + 1e-9)
    v = np.arange(n_top + 1, dtype=np.float64) * cfg.dv_mps
    for extra in (v_start_mps, v_end_mps):
        if np.min(np.abs(v - extra)) > _SPEED_TOL_MPS:
            v = np.sort(np.append(v, extra))

    def index_of(speed: float) -> int:
        return int(np.argmin(np.abs(v - speed)))

    hi = np.searchsorted(v, limits + _SPEED_TOL_MPS, side="right") - 1
    lo = np.zeros_like(hi)
    is_stop = np.zeros(len(s), dtype=bool)
    for p in stops:
        k = int(np.argmin(np.abs(s - p)))
        is_stop[k] = True
    hi[is_stop] = 0
    forced = np.zeros(len(s), dtype=bool)
    forced[[0, -1]] = True
    lo[0] = hi[0] = index_of(v_start_mps)
    lo[-1] = hi[-1] = index_of(v_end_mps)
    below = np.flatnonzero((hi == 0) & ~is_stop & ~forced)
    if below.size:
        k = int(below[0])
        raise InfeasibleProblem(
            "speed limit below the speed grid",
            float(s[k]),
            f"limit {limits[k]:.3f} m/s < first grid speed {v[1]:.3f} m/s (use a smaller dv_mps)",
        )

    mid = 0.5 * (s[:-1] + s[1:])
    grade = route.segment_grade_rad[route.segment_index(mid)]
    vp = vehicle
    fparams = dp.force_params(
        effective_mass_kg=vp.effective_mass_kg,
        rolling_force_n=vp.mass_kg * GRAVITY_MPS2 * vp.rolling_coefficient,
        weight_n=vp.mass_kg * GRAVITY_MPS2,
        aero_coef_kg_m=0.5 * vp.air_density_kg_m3 * vp.frontal_area_m2 * vp.drag_coefficient,
        max_tractive_force_n=vp.max_tractive_force_n,
        max_wheel_power_w=vp.transmission_efficiency * (vp.max_power_w - vp.accessory_power_w),
    )
    problem = dp.DPProblem(
        v_grid_mps=v,
        stage_length_m=stage_lengths,
        grade_rad=grade,
        lo_idx=lo,
        hi_idx=hi,
        accel_min_mps2=-min(cfg.comfort_decel_mps2, vp.max_brake_decel_mps2),
        accel_max_mps2=cfg.comfort_accel_mps2,
        force_params=fparams,
        rate_fn=fuel_model.jit_rate,
        rate_params=fuel_model.jit_params(),
    )
    s.setflags(write=False)
    limits.setflags(write=False)
    return EcoCruiseProblem(
        route=route,
        vehicle=vehicle,
        fuel_model=fuel_model,
        config=cfg,
        s_m=s,
        speed_limit_mps=limits,
        stop_positions_m=tuple(float(x) for x in stops),
        v_start_mps=float(v[lo[0]]),
        v_end_mps=float(v[lo[-1]]),
        dp_problem=problem,
    )


def solve_eco_cruise(
    route: Route,
    vehicle: VehicleParams,
    fuel_model: FuelModel,
    config: DPConfig | None = None,
    *,
    stop_at_signals: bool = True,
    stop_at_stop_signs: bool = True,
    trip_time_s: float | None = None,
    s_start_m: float = 0.0,
    s_end_m: float | None = None,
    v_start_mps: float = 0.0,
    v_end_mps: float = 0.0,
) -> SpeedProfile:
    """The fuel-optimal Eco-Cruise profile (cost fuel + w x time, or least fuel within ``trip_time_s``).

    Stops at every STOP sign and, with ``stop_at_signals`` (the paper's case 1), at every traffic light.
    Raises :class:`InfeasibleProblem` naming the constraint and position when no admissible profile exists.
    """
    problem = build_problem(
        route,
        vehicle,
        fuel_model,
        config,
        stop_at_signals=stop_at_signals,
        stop_at_stop_signs=stop_at_stop_signs,
        s_start_m=s_start_m,
        s_end_m=s_end_m,
        v_start_mps=v_start_mps,
        v_end_mps=v_end_mps,
    )
    if trip_time_s is not None:
        return problem.solve_for_trip_time(trip_time_s)
    return problem.solve()
