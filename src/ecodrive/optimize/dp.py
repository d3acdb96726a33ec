"""Generic distance-based dynamic programming over a speed grid (the paper's section 3.1, eq. 1-11, Figure 5).

The horizon is cut into ``N`` stages of lengths ``ds[k]``; the state is the speed at the ``N + 1`` stage
boundaries (nodes), taken from a sorted speed grid ``v`` with ``v[0] = 0``. Node ``k`` admits the grid indices
``lo[k] .. hi[k]`` (speed limit, mandatory stops, start and end speeds).

A transition ``v_i -> v_j`` over stage ``k`` has the constant acceleration ``a = (v_j^2 - v_i^2) / (2 ds)``
and lasts ``dt = 2 ds / (v_i + v_j)`` (``0 -> 0`` is impossible: the car would never leave the node). It is
admissible when

- ``a_min <= a <= a_max`` (comfort limits, with the brake limit folded into ``a_min``), and
- the tractive force it needs, ``m_e a + road load``, is at most the traction limit ``min(F_max, P_max / v)``
  at the stage's highest speed ``max(v_i, v_j)``. Road load grows and the limit shrinks with speed, so that is
  where the margin is smallest: the constraint then holds all along the stage.

Stage cost (the running cost of eq. 1): ``(rate(v_m, a, grade) + w) * dt`` with ``v_m = (v_i + v_j) / 2``, the
speed at the stage's time midpoint (the speed is linear in time at constant acceleration). This is the
midpoint rule of the fuel integral; ``w`` [g/s] prices the time. ``rate`` is a numba-compiled fuel function
``f(v, a, sin_g, cos_g, p)`` (see :mod:`ecodrive.vehicle.fuel`), called inside the kernel.

The backward recursion (Figure 5) visits, for each ``v_i``, only the ``j`` range the acceleration limits allow
(found with two monotone pointers, never an ``nv x nv`` loop), keeps the argmin per stage and node (``int16``
when the grid is small enough, else ``int32``), and the optimal path is recovered forward from the start node.
Transition costs depend only on the stage's length and grade, so the kernel computes them once for a run of
consecutive stages with the same length and grade (a road segment) and reuses them; the result is identical to
evaluating every transition of every stage.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numba import types

ACCEL_TOL_MPS2 = 1e-9
"""Tolerance on the acceleration limits, so a transition exactly at a limit is not lost to rounding
[m/s^2]."""

_F64 = types.float64
_VEC = types.Array(types.float64, 1, "C")
_IVEC = types.Array(types.int64, 1, "C")
RATE_SIGNATURE = _F64(_F64, _F64, _F64, _F64, _VEC)
"""Signature of a fuel-rate function ``f(v, a, sin_g, cos_g, p) -> g/s`` (see
:mod:`ecodrive.vehicle.fuel`)."""
RateFnType = types.FunctionType(RATE_SIGNATURE)
"""The kernels take the fuel function as a first-class function of this type rather than as a dispatcher
object: the compiled kernels then do not depend on the identity of the function and stay in numba's on-disk
cache."""

# Layout of the force-limit vector ``force_params`` (see :func:`force_params`).
FP_MEFF, FP_ROLL_N, FP_WEIGHT_N, FP_AERO, FP_FMAX_N, FP_PMAX_W = range(6)


def force_params(
    effective_mass_kg: float,
    rolling_force_n: float,
    weight_n: float,
    aero_coef_kg_m: float,
    max_tractive_force_n: float,
    max_wheel_power_w: float,
) -> np.ndarray:
    """The vector the kernel's traction check reads.

    Tractive force needed: ``m_e a + rolling_force cos(grade) + weight sin(grade) + aero v^2`` [N], at most
    ``min(max_tractive_force, max_wheel_power / v)`` [N].
    """
    return np.array(
        [
            effective_mass_kg,
            rolling_force_n,
            weight_n,
            aero_coef_kg_m,
            max_tractive_force_n,
            max_wheel_power_w,
        ],
        dtype=np.float64,
    )


@dataclass(frozen=True, eq=False)
class DPProblem:
    """The data of one distance-based DP: nodes, stages, speed grid, limits and the cost function."""

    v_grid_mps: np.ndarray
    """Sorted speed grid, ``v_grid_mps[0] == 0`` [m/s]."""
    stage_length_m: np.ndarray
    """Length of each stage, ``N`` values [m]."""
    grade_rad: np.ndarray
    """Road grade of each stage, ``N`` values [rad]."""
    lo_idx: np.ndarray
    """Lowest admissible grid index at each node, ``N + 1`` values."""
    hi_idx: np.ndarray
    """Highest admissible grid index at each node, ``N + 1`` values."""
    accel_min_mps2: float
    """Lowest admissible stage acceleration (negative) [m/s^2]."""
    accel_max_mps2: float
    """Highest admissible stage acceleration [m/s^2]."""
    force_params: np.ndarray
    """Traction-limit vector, see :func:`force_params`."""
    rate_fn: Any
    """numba-compiled fuel rate ``f(v, a, sin_g, cos_g, p) -> g/s``."""
    rate_params: np.ndarray
    """Parameter vector ``p`` of ``rate_fn``."""

    def __post_init__(self) -> None:
        # Contiguous, writable copies: numba's typed kernels take mutable C arrays.
        v = np.array(self.v_grid_mps, dtype=np.float64)
        ds = np.array(self.stage_length_m, dtype=np.float64)
        g = np.array(self.grade_rad, dtype=np.float64)
        lo = np.array(self.lo_idx, dtype=np.int64)
        hi = np.array(self.hi_idx, dtype=np.int64)
        n = ds.shape[0]
        if v.ndim != 1 or v.shape[0] < 2 or v[0] != 0.0 or np.any(np.diff(v) <= 0):
            raise ValueError("v_grid_mps must be increasing, start at 0 and hold at least two speeds")
        if n < 1 or np.any(ds <= 0) or g.shape != (n,) or lo.shape != (n + 1,) or hi.shape != (n + 1,):
            raise ValueError("need N >= 1 positive stage lengths, N grades and N + 1 node bounds")
        if np.any(lo < 0) or np.any(hi >= v.shape[0]) or np.any(lo > hi):
            raise ValueError("node bounds must satisfy 0 <= lo <= hi < len(v_grid_mps)")
        if not self.accel_min_mps2 < 0 < self.accel_max_mps2:
            raise ValueError("need accel_min_mps2 < 0 < accel_max_mps2")
        for name, arr in (
            ("v_grid_mps", v),
            ("stage_length_m", ds),
            ("grade_rad", g),
            ("lo_idx", lo),
            ("hi_idx", hi),
        ):
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "force_params", np.array(self.force_params, dtype=np.float64))
        object.__setattr__(self, "rate_params", np.array(self.rate_params, dtype=np.float64))

    @property
    def n_stages(self) -> int:
        """Number of stages ``N``."""
        return int(self.stage_length_m.shape[0])

    @property
    def n_speeds(self) -> int:
        """Number of grid speeds."""
        return int(self.v_grid_mps.shape[0])


@dataclass(frozen=True, eq=False)
class DPSolution:
    """Result of one backward recursion and forward recovery."""

    path_idx: np.ndarray
    """Grid index of the optimal speed at each node (``N + 1`` values); empty if infeasible."""
    cost: float
    """Optimal total cost ``sum (rate + w) dt`` [g]; ``inf`` if infeasible."""
    time_weight_g_per_s: float
    """Time weight ``w`` the cost used [g/s]."""
    transitions_visited: int
    """Transitions ``(k, i, j)`` the recursion compared (within the acceleration limits and node bounds)."""
    cost_evaluations: int
    """Transition costs computed (fuel function calls), after reuse across stages of equal length and
    grade."""

    @property
    def feasible(self) -> bool:
        """Whether a path from the start node to the end node exists."""
        return math.isfinite(self.cost)


@numba.njit(cache=True)
def _traction_ok(vh: float, a: float, sin_g: float, cos_g: float, fp: np.ndarray) -> bool:
    """Tractive force for acceleration ``a`` at speed ``vh`` (> 0) within the traction limit."""
    need = fp[FP_MEFF] * a + fp[FP_ROLL_N] * cos_g + fp[FP_WEIGHT_N] * sin_g + fp[FP_AERO] * vh * vh
    cap = fp[FP_PMAX_W] / vh
    if cap > fp[FP_FMAX_N]:
        cap = fp[FP_FMAX_N]
    return need <= cap


@numba.njit(cache=True)
def _accel_window(
    v2: np.ndarray, i: int, jl: int, jh: int, inv_two_ds: float, a_min: float, a_max: float
) -> tuple[int, int]:
    """Advance the monotone pointers to the j range ``[jl, jh)`` with ``a_min <= a(i, j) <= a_max``."""
    nv = v2.shape[0]
    while jl < nv and (v2[jl] - v2[i]) * inv_two_ds < a_min - ACCEL_TOL_MPS2:
        jl += 1
    if jh < jl:
        jh = jl
    while jh < nv and (v2[jh] - v2[i]) * inv_two_ds <= a_max + ACCEL_TOL_MPS2:
        jh += 1
    return jl, jh


@numba.njit(cache=True)
def _max_window(v2: np.ndarray, ds_values: np.ndarray, a_min: float, a_max: float) -> int:
    """Widest j range any ``v_i`` has over the given stage lengths (the band width to allocate)."""
    width = 1
    for d in ds_values:
        inv = 0.5 / d
        jl = 0
        jh = 0
        for i in range(v2.shape[0]):
            jl, jh = _accel_window(v2, i, jl, jh, inv, a_min, a_max)
            if jh - jl > width:
                width = jh - jl
    return width


@numba.njit(cache=True)
def _fill_band(
    v: np.ndarray,
    v2: np.ndarray,
    ds: float,
    sin_g: float,
    cos_g: float,
    a_min: float,
    a_max: float,
    fp: np.ndarray,
    rate_fn: Any,
    rp: np.ndarray,
    w: float,
    jstart: np.ndarray,
    jcount: np.ndarray,
    band: np.ndarray,
) -> int:
    """Costs of every admissible transition of a stage: ``band[i, j - jstart[i]]`` for ``j`` in
    ``jstart[i] .. jstart[i] + jcount[i] - 1``. Returns the number of fuel-function calls."""
    nv = v.shape[0]
    two_ds = 2.0 * ds
    inv_two_ds = 0.5 / ds
    jl = 0
    jh = 0
    evals = 0
    for i in range(nv):
        jl, jh = _accel_window(v2, i, jl, jh, inv_two_ds, a_min, a_max)
        vi = v[i]
        js = jl
        if i == 0 and js == 0:
            js = 1  # 0 -> 0 never leaves the node
        count = 0
        for j in range(js, jh):
            vj = v[j]
            a = (v2[j] - v2[i]) * inv_two_ds
            vh = vj if vj > vi else vi
            # Needed force rises with j and the limit falls with j: the first failure ends the range.
            if not _traction_ok(vh, a, sin_g, cos_g, fp):
                break
            dt = two_ds / (vi + vj)
            band[i, count] = (rate_fn(0.5 * (vi + vj), a, sin_g, cos_g, rp) + w) * dt
            count += 1
        evals += count
        jstart[i] = js
        jcount[i] = count
    return evals


def _backward(
    v: np.ndarray,
    ds: np.ndarray,
    sin_g: np.ndarray,
    cos_g: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    a_min: float,
    a_max: float,
    fp: np.ndarray,
    rate_fn: Any,
    rp: np.ndarray,
    w: float,
    width: int,
    policy: np.ndarray,
) -> tuple[np.ndarray, int, int]:
    """Backward recursion. Fills ``policy[k, i]`` (next node's index, -1 if none) and returns the cost-to-go
    at node 0, the transitions visited and the fuel-function calls."""
    nv = v.shape[0]
    n = ds.shape[0]
    v2 = v * v
    inf = np.inf
    j_next = np.full(nv, inf)
    j_cur = np.full(nv, inf)
    for i in range(lo[n], hi[n] + 1):
        j_next[i] = 0.0
    jstart = np.zeros(nv, dtype=np.int64)
    jcount = np.zeros(nv, dtype=np.int64)
    band = np.empty((nv, width))
    visited = 0
    evals = 0
    for k in range(n - 1, -1, -1):
        if k == n - 1 or ds[k] != ds[k + 1] or sin_g[k] != sin_g[k + 1] or cos_g[k] != cos_g[k + 1]:
            evals += _fill_band(
                v, v2, ds[k], sin_g[k], cos_g[k], a_min, a_max, fp, rate_fn, rp, w, jstart, jcount, band
            )
        lo_n = lo[k + 1]
        hi_n = hi[k + 1]
        j_cur[:] = inf
        for i in range(lo[k], hi[k] + 1):
            js = jstart[i]
            a = js if js > lo_n else lo_n
            b = js + jcount[i]
            if b > hi_n + 1:
                b = hi_n + 1
            best = inf
            bj = -1
            for j in range(a, b):
                c = band[i, j - js] + j_next[j]
                if c < best:
                    best = c
                    bj = j
            if b > a:
                visited += b - a
            j_cur[i] = best
            policy[k, i] = bj
        j_cur, j_next = j_next, j_cur
    return j_next.copy(), visited, evals


@numba.njit(cache=True)
def _recover(policy: np.ndarray, i0: int) -> np.ndarray:
    n = policy.shape[0]
    path = np.empty(n + 1, dtype=np.int64)
    path[0] = i0
    for k in range(n):
        path[k + 1] = policy[k, path[k]]
    return path


@functools.cache
def _kernels() -> tuple[Any, Any]:
    """The two kernels that call the fuel function, compiled (or loaded from the cache) on first use."""
    backward = numba.njit(
        [
            (_VEC, _VEC, _VEC, _VEC, _IVEC, _IVEC, _F64, _F64, _VEC, RateFnType, _VEC, _F64, types.int64, pol)
            for pol in (types.Array(types.int16, 2, "C"), types.Array(types.int32, 2, "C"))
        ],
        cache=True,
    )(_backward)
    stages = numba.njit([(_VEC, _VEC, _VEC, _VEC, RateFnType, _VEC)], cache=True)(_path_stages)
    return backward, stages


def _arrays(problem: DPProblem) -> tuple[np.ndarray, np.ndarray]:
    return np.sin(problem.grade_rad), np.cos(problem.grade_rad)


def solve_dp(problem: DPProblem, time_weight_g_per_s: float) -> DPSolution:
    """Minimise ``sum (fuel rate + w) dt`` over the grid paths from the start node(s) to the end node(s).

    With several admissible speeds at node 0 the cheapest start is taken. An infeasible problem returns a
    solution with ``cost = inf`` (see :func:`first_unreachable_node` to locate the cause).
    """
    if not (time_weight_g_per_s >= 0 and math.isfinite(time_weight_g_per_s)):
        raise ValueError(f"time weight must be finite and >= 0, got {time_weight_g_per_s!r}")
    p = problem
    sin_g, cos_g = _arrays(p)
    v2 = p.v_grid_mps * p.v_grid_mps
    width = _max_window(v2, np.unique(p.stage_length_m), p.accel_min_mps2, p.accel_max_mps2)
    dtype = np.int16 if p.n_speeds < np.iinfo(np.int16).max else np.int32
    policy = np.full((p.n_stages, p.n_speeds), -1, dtype=dtype)
    cost_to_go, visited, evals = _kernels()[0](
        p.v_grid_mps,
        p.stage_length_m,
        sin_g,
        cos_g,
        p.lo_idx,
        p.hi_idx,
        p.accel_min_mps2,
        p.accel_max_mps2,
        p.force_params,
        p.rate_fn,
        p.rate_params,
        float(time_weight_g_per_s),
        width,
        policy,
    )
    lo0, hi0 = int(p.lo_idx[0]), int(p.hi_idx[0])
    i0 = lo0 + int(np.argmin(cost_to_go[lo0 : hi0 + 1]))
    cost = float(cost_to_go[i0])
    path = _recover(policy, i0) if math.isfinite(cost) else np.empty(0, dtype=np.int64)
    return DPSolution(
        path_idx=path,
        cost=cost,
        time_weight_g_per_s=float(time_weight_g_per_s),
        transitions_visited=int(visited),
        cost_evaluations=int(evals),
    )


@numba.njit(cache=True)
def _forward_reach(
    v: np.ndarray,
    ds: np.ndarray,
    sin_g: np.ndarray,
    cos_g: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    a_min: float,
    a_max: float,
    fp: np.ndarray,
) -> tuple[int, bool, bool]:
    """First node no admissible path reaches, with what reaches it when its own bounds are ignored.

    Returns ``(k, raw, comfort)``: ``k = -1`` if the end is reachable; ``raw`` is true if some speed (outside
    the node's bounds) is reachable at node ``k`` with all transition constraints; ``comfort`` is true if some
    speed is reachable with the acceleration limits alone (no traction limit, no bounds).
    """
    nv = v.shape[0]
    n = ds.shape[0]
    v2 = v * v
    cur = np.zeros(nv, dtype=np.bool_)
    nxt = np.zeros(nv, dtype=np.bool_)
    for i in range(lo[0], hi[0] + 1):
        cur[i] = True
    for k in range(n):
        inv = 0.5 / ds[k]
        nxt[:] = False
        raw = False
        comfort = False
        jl = 0
        jh = 0
        for i in range(nv):
            jl, jh = _accel_window(v2, i, jl, jh, inv, a_min, a_max)
            if not cur[i]:
                continue
            for j in range(jl, jh):
                if i == 0 and j == 0:
                    continue
                comfort = True
                vh = v[j] if v[j] > v[i] else v[i]
                if not _traction_ok(vh, (v2[j] - v2[i]) * inv, sin_g[k], cos_g[k], fp):
                    break
                raw = True
                if lo[k + 1] <= j <= hi[k + 1]:
                    nxt[j] = True
        found = False
        for j in range(nv):
            if nxt[j]:
                found = True
                break
        if not found:
            return k + 1, raw, comfort
        cur, nxt = nxt, cur
    return -1, True, True


@dataclass(frozen=True)
class Unreachable:
    """Where and why no admissible path gets through."""

    node: int
    """First node no admissible path reaches."""
    cause: str
    """``"bounds"`` (speeds are reachable, but not within the node's bounds), ``"traction"`` (the acceleration
    limits allow a transition, the traction limit none) or ``"accel"`` (the acceleration limits allow
    none)."""


def first_unreachable_node(problem: DPProblem) -> Unreachable | None:
    """Locate the cause of infeasibility by forward reachability; ``None`` if the end node is reachable."""
    p = problem
    sin_g, cos_g = _arrays(p)
    k, raw, comfort = _forward_reach(
        p.v_grid_mps,
        p.stage_length_m,
        sin_g,
        cos_g,
        p.lo_idx,
        p.hi_idx,
        p.accel_min_mps2,
        p.accel_max_mps2,
        p.force_params,
    )
    if k < 0:
        return None
    cause = "bounds" if raw else ("traction" if comfort else "accel")
    return Unreachable(node=int(k), cause=cause)


def _path_stages(
    v: np.ndarray, ds: np.ndarray, sin_g: np.ndarray, cos_g: np.ndarray, rate_fn: Any, rp: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = ds.shape[0]
    accel = np.empty(n)
    dt = np.empty(n)
    rate = np.empty(n)
    for k in range(n):
        vi = v[k]
        vj = v[k + 1]
        accel[k] = (vj * vj - vi * vi) * (0.5 / ds[k])
        dt[k] = 2.0 * ds[k] / (vi + vj) if vi + vj > 0.0 else np.inf
        rate[k] = rate_fn(0.5 * (vi + vj), accel[k], sin_g[k], cos_g[k], rp)
    return accel, dt, rate


def path_stages(problem: DPProblem, v_nodes_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Acceleration [m/s^2], duration [s] and fuel rate [g/s] of every stage of a node-speed sequence,
    evaluated exactly as the kernel evaluates a transition (the speeds need not lie on the grid)."""
    v = np.array(v_nodes_mps, dtype=np.float64)  # a writable copy (the typed kernel takes mutable arrays)
    if v.shape != (problem.n_stages + 1,):
        raise ValueError(f"need {problem.n_stages + 1} node speeds, got shape {v.shape}")
    if np.any(v < 0) or not np.all(np.isfinite(v)):
        raise ValueError("node speeds must be finite and >= 0")
    sin_g, cos_g = _arrays(problem)
    return _kernels()[1](v, problem.stage_length_m, sin_g, cos_g, problem.rate_fn, problem.rate_params)


def path_violations(problem: DPProblem, v_nodes_mps: np.ndarray) -> list[tuple[int, str]]:
    """Constraints a node-speed sequence breaks, as ``(stage or node index, constraint)`` pairs (empty if
    none).

    Node bounds are checked against the grid speeds ``v_grid[lo]`` and ``v_grid[hi]``.
    """
    p = problem
    v = np.asarray(v_nodes_mps, dtype=np.float64)
    out: list[tuple[int, str]] = []
    tol = 1e-9
    vmin = p.v_grid_mps[p.lo_idx]
    vmax = p.v_grid_mps[p.hi_idx]
    for k in np.flatnonzero((v < vmin - tol) | (v > vmax + tol)):
        out.append((int(k), "node bounds"))
    accel, dt, _ = path_stages(p, v)
    for k in np.flatnonzero(~np.isfinite(dt)):
        out.append((int(k), "stage from rest to rest"))
    for k in np.flatnonzero(accel > p.accel_max_mps2 + ACCEL_TOL_MPS2):
        out.append((int(k), "acceleration limit"))
    for k in np.flatnonzero(accel < p.accel_min_mps2 - ACCEL_TOL_MPS2):
        out.append((int(k), "deceleration limit"))
    sin_g, cos_g = _arrays(p)
    vh = np.maximum(v[:-1], v[1:])
    for k in range(p.n_stages):
        if vh[k] > 0 and not _traction_ok(vh[k], accel[k], sin_g[k], cos_g[k], p.force_params):
            out.append((k, "traction limit"))
    return sorted(out)


@numba.njit(cache=True)
def _fastest_path(
    v: np.ndarray,
    ds: np.ndarray,
    sin_g: np.ndarray,
    cos_g: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    a_min: float,
    a_max: float,
    fp: np.ndarray,
) -> tuple[np.ndarray, int]:
    nv = v.shape[0]
    n = ds.shape[0]
    v2 = v * v
    upper = hi.copy()
    for k in range(n - 1, -1, -1):
        # Highest speed that can still brake to the next node's envelope within a_min.
        cap2 = v2[upper[k + 1]] - 2.0 * ds[k] * (a_min - ACCEL_TOL_MPS2)
        u = upper[k]
        while u > 0 and v2[u] > cap2:
            u -= 1
        upper[k] = u
    path = np.empty(n + 1, dtype=np.int64)
    path[0] = upper[0]
    if path[0] < lo[0]:
        return path, 0
    for k in range(n):
        i = path[k]
        inv = 0.5 / ds[k]
        best = -1
        for j in range(min(upper[k + 1], nv - 1), lo[k + 1] - 1, -1):
            if i == 0 and j == 0:
                continue
            a = (v2[j] - v2[i]) * inv
            if a > a_max + ACCEL_TOL_MPS2:
                continue
            if a < a_min - ACCEL_TOL_MPS2:
                break
            vh = v[j] if v[j] > v[i] else v[i]
            if _traction_ok(vh, a, sin_g[k], cos_g[k], fp):
                best = j
                break
        if best < 0:
            return path, k + 1
        path[k + 1] = best
    return path, -1


def fastest_path(problem: DPProblem) -> tuple[np.ndarray, int]:
    """The "drive at the limit" grid path: at each node the highest speed reachable with the acceleration and
    traction limits from which every later bound can still be met by braking within ``a_min``.

    Returns ``(path_idx, failed_node)`` with ``failed_node = -1`` on success.
    """
    p = problem
    sin_g, cos_g = _arrays(p)
    path, failed = _fastest_path(
        p.v_grid_mps,
        p.stage_length_m,
        sin_g,
        cos_g,
        p.lo_idx,
        p.hi_idx,
        p.accel_min_mps2,
        p.accel_max_mps2,
        p.force_params,
    )
    return path, int(failed)
