"""The Route: one distance-indexed description of the road that the DP, the controllers and both backends share.

Positions ``s`` are metres along the ego's direction from the start of the route. Grades are constant within a
segment (the elevation is linear between segment ends), speed limits are constant within a segment.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ecodrive.scenario import Scenario

SignalState = Literal["G", "Y", "R"]


@dataclass(frozen=True)
class Signal:
    """A fixed-time traffic light for the route's direction: green from ``offset_s`` (mod cycle), then yellow, then red."""

    id: str
    position_m: float
    """Stop line [m along the route]."""
    cycle_s: float
    """Cycle length [s]."""
    green_s: float
    """Green duration [s]."""
    yellow_s: float
    """Yellow duration [s]."""
    offset_s: float
    """Time at which a green begins, modulo the cycle [s]."""

    @property
    def red_s(self) -> float:
        """Red duration [s]."""
        return self.cycle_s - self.green_s - self.yellow_s

    def phase_time_s(self, t_s: float) -> float:
        """Time since the current cycle's green began, in [0, cycle) [s]."""
        return (t_s - self.offset_s) % self.cycle_s

    def state_at(self, t_s: float) -> SignalState:
        """Signal state at absolute time ``t_s``."""
        tau = self.phase_time_s(t_s)
        if tau < self.green_s:
            return "G"
        if tau < self.green_s + self.yellow_s:
            return "Y"
        return "R"

    def time_to_switch_s(self, t_s: float) -> float:
        """Time until the current state ends [s]."""
        tau = self.phase_time_s(t_s)
        if tau < self.green_s:
            return self.green_s - tau
        if tau < self.green_s + self.yellow_s:
            return self.green_s + self.yellow_s - tau
        return self.cycle_s - tau

    def next_green_start_s(self, t_s: float) -> float:
        """Absolute start time of the first green that begins after ``t_s`` (or now, if one begins at ``t_s``)."""
        tau = self.phase_time_s(t_s)
        return t_s + (0.0 if tau == 0 else self.cycle_s - tau)

    def green_windows(self, t0_s: float, t1_s: float) -> list[tuple[float, float]]:
        """Green intervals [start, end) overlapping [t0, t1] (absolute times) [s]."""
        k0 = math.floor((t0_s - self.offset_s) / self.cycle_s) - 1
        out = []
        k = k0
        while True:
            start = self.offset_s + k * self.cycle_s
            if start > t1_s:
                break
            end = start + self.green_s
            if end > t0_s:
                out.append((max(start, t0_s), end))
            k += 1
        return out


@dataclass(frozen=True)
class StopSign:
    """An all-way STOP sign; its position comes from the map."""

    id: str
    position_m: float
    """Stop line [m along the route]."""


@dataclass(frozen=True)
class Route:
    """Distance-indexed road: speed limits, grade and elevation per segment; signals and STOP signs."""

    name: str
    segment_start_m: np.ndarray
    """Start of each segment [m]."""
    segment_end_m: np.ndarray
    """End of each segment [m]."""
    segment_speed_limit_mps: np.ndarray
    """Speed limit of each segment [m/s]."""
    segment_grade_rad: np.ndarray
    """Grade of each segment [rad], positive uphill."""
    boundary_elevation_m: np.ndarray
    """Elevation at each segment boundary (n_segments + 1 values) [m]."""
    signals: tuple[Signal, ...]
    stop_signs: tuple[StopSign, ...]
    lanes_per_direction: int

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Route:
        """Build the route of a validated scenario."""
        segs = scenario.route.segments
        elev = [scenario.route.start_elevation_m]
        for s in segs:
            elev.append(elev[-1] if s.end_elevation_m is None else s.end_elevation_m)
        signals = tuple(
            Signal(sid, s.position_m, s.cycle_s, s.green_s, s.yellow_s, s.offset_s)
            for sid, s in zip(scenario.signal_ids(), scenario.route.signals, strict=True)
        )
        stops = tuple(
            StopSign(sid, s.position_m)
            for sid, s in zip(scenario.stop_sign_ids(), scenario.route.stop_signs, strict=True)
        )
        return cls.from_arrays(
            scenario.name,
            segment_length_m=[s.length_m for s in segs],
            speed_limit_mps=[s.speed_limit_mps for s in segs],
            boundary_elevation_m=elev,
            signals=signals,
            stop_signs=stops,
            lanes_per_direction=scenario.route.lanes_per_direction,
        )

    @classmethod
    def from_arrays(
        cls,
        name: str,
        segment_length_m: ArrayLike,
        speed_limit_mps: ArrayLike,
        boundary_elevation_m: ArrayLike | None = None,
        signals: tuple[Signal, ...] = (),
        stop_signs: tuple[StopSign, ...] = (),
        lanes_per_direction: int = 1,
    ) -> Route:
        """A route from plain arrays: the length and speed limit of each segment, the elevation at each of the
        ``n + 1`` segment boundaries (flat when omitted), the signals and STOP signs (in any order) and the lanes
        per direction. Raises ``ValueError`` naming the array that is not valid."""
        lengths = np.asarray(segment_length_m, dtype=float)
        limits = np.asarray(speed_limit_mps, dtype=float)
        if lengths.ndim != 1 or lengths.size == 0:
            raise ValueError("segment_length_m must be a non-empty 1-D array")
        if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise ValueError("segment_length_m must be finite and positive")
        if limits.shape != lengths.shape or not np.all(np.isfinite(limits)) or np.any(limits <= 0):
            raise ValueError("speed_limit_mps must hold one finite, positive limit per segment")
        elev = (
            np.zeros(lengths.size + 1)
            if boundary_elevation_m is None
            else np.asarray(boundary_elevation_m, float)
        )
        if elev.shape != (lengths.size + 1,) or not np.all(np.isfinite(elev)):
            raise ValueError(
                "boundary_elevation_m must hold one finite elevation per segment boundary (n + 1)"
            )
        if not (isinstance(lanes_per_direction, int) and lanes_per_direction >= 1):
            raise ValueError("lanes_per_direction must be an integer >= 1")
        ends = np.cumsum(lengths)
        for item in (*signals, *stop_signs):
            if not 0.0 < item.position_m < ends[-1]:
                raise ValueError(f"{item.id} at {item.position_m} m is not on the route (0, {ends[-1]:g}) m")
        return cls(
            name=name,
            segment_start_m=ends - lengths,
            segment_end_m=ends,
            segment_speed_limit_mps=limits,
            segment_grade_rad=np.arctan(np.diff(elev) / lengths),
            boundary_elevation_m=elev,
            signals=tuple(sorted(signals, key=lambda x: x.position_m)),
            stop_signs=tuple(sorted(stop_signs, key=lambda x: x.position_m)),
            lanes_per_direction=lanes_per_direction,
        )

    def __post_init__(self) -> None:
        # plain-Python copies for the scalar lookups of the control loop (numpy is slow on scalars)
        object.__setattr__(self, "_ends", [float(x) for x in self.segment_end_m])
        object.__setattr__(self, "_limits", [float(x) for x in self.segment_speed_limit_mps])
        object.__setattr__(self, "_grades", [float(x) for x in self.segment_grade_rad])
        # per segment: the next change of the speed limit after it (what next_speed_limit returns)
        limits = self.segment_speed_limit_mps
        nxt: list[tuple[float, float] | None] = []
        for i in range(len(limits)):
            change = None
            for k in range(i + 1, len(limits)):
                if limits[k] != limits[i]:
                    change = (float(self.segment_start_m[k]), float(limits[k]))
                    break
            nxt.append(change)
        object.__setattr__(self, "_next_limit", nxt)
        # stop-line positions for bisection, when the items are in route order (as from_scenario makes them)
        for name, items in (("_signal_pos", self.signals), ("_stop_sign_pos", self.stop_signs)):
            pos = [x.position_m for x in items]
            object.__setattr__(self, name, pos if pos == sorted(pos) else None)

    @property
    def length_m(self) -> float:
        """Total length [m]."""
        return float(self.segment_end_m[-1])

    def _index_at(self, s_m: float) -> int:
        ends: list[float] = self._ends  # type: ignore[attr-defined]
        return min(bisect.bisect_right(ends, s_m), len(ends) - 1)

    def speed_limit_at(self, s_m: float) -> float:
        """Speed limit at one position [m/s] (scalar fast path of :meth:`speed_limit_mps`)."""
        return self._limits[self._index_at(s_m)]  # type: ignore[attr-defined]

    def grade_at(self, s_m: float) -> float:
        """Grade at one position [rad] (scalar fast path of :meth:`grade_rad`)."""
        return self._grades[self._index_at(s_m)]  # type: ignore[attr-defined]

    def segment_index(self, s_m: ArrayLike) -> np.ndarray:
        """Index of the segment holding each position (a boundary belongs to the segment after it)."""
        s = np.asarray(s_m, dtype=float)
        idx = np.searchsorted(self.segment_end_m, s, side="right")
        return np.clip(idx, 0, len(self.segment_end_m) - 1)

    def speed_limit_mps(self, s_m: ArrayLike) -> np.ndarray:
        """Speed limit at each position [m/s]."""
        return self.segment_speed_limit_mps[self.segment_index(s_m)]

    def speed_limit_between_mps(self, s0_m: ArrayLike, s1_m: ArrayLike) -> np.ndarray:
        """Lowest speed limit over [s0, s1] (every segment the interval touches) [m/s]."""
        i0 = self.segment_index(s0_m)
        i1 = np.searchsorted(self.segment_end_m, np.asarray(s1_m, float), side="left")
        i1 = np.clip(i1, 0, len(self.segment_end_m) - 1)
        lim = self.segment_speed_limit_mps
        i0, i1 = np.broadcast_arrays(i0, i1)
        out = np.empty(i0.shape)
        for k, (a, b) in enumerate(zip(np.ravel(i0), np.ravel(i1), strict=True)):
            out.flat[k] = lim[min(a, b) : max(a, b) + 1].min()
        return out

    def next_speed_limit(self, s_m: float) -> tuple[float, float] | None:
        """(position [m], limit [m/s]) of the next change of the speed limit after ``s_m``, or ``None``."""
        return self._next_limit[self._index_at(s_m)]  # type: ignore[attr-defined,no-any-return]

    def grade_rad(self, s_m: ArrayLike) -> np.ndarray:
        """Grade at each position [rad] (constant within a segment)."""
        return self.segment_grade_rad[self.segment_index(s_m)]

    def elevation_m(self, s_m: ArrayLike) -> np.ndarray:
        """Elevation at each position [m] (linear within a segment)."""
        bounds = np.concatenate([[0.0], self.segment_end_m])
        return np.interp(np.asarray(s_m, float), bounds, self.boundary_elevation_m)

    def intersections(self) -> list[Signal | StopSign]:
        """Signals and STOP signs in route order."""
        items: list[Signal | StopSign] = [*self.signals, *self.stop_signs]
        return sorted(items, key=lambda x: x.position_m)

    def next_signal(self, s_m: float) -> Signal | None:
        """The first signal whose stop line is at or ahead of ``s_m``."""
        pos: list[float] | None = self._signal_pos  # type: ignore[attr-defined]
        if pos is not None and s_m == s_m:  # (a NaN position finds nothing, as in the loop)
            k = bisect.bisect_left(pos, s_m)
            return self.signals[k] if k < len(pos) else None
        for sig in self.signals:
            if sig.position_m >= s_m:
                return sig
        return None

    def next_stop_sign(self, s_m: float) -> StopSign | None:
        """The first STOP sign whose stop line is at or ahead of ``s_m``."""
        pos: list[float] | None = self._stop_sign_pos  # type: ignore[attr-defined]
        if pos is not None and s_m == s_m:  # (a NaN position finds nothing, as in the loop)
            k = bisect.bisect_left(pos, s_m)
            return self.stop_signs[k] if k < len(pos) else None
        for st in self.stop_signs:
            if st.position_m >= s_m:
                return st
        return None
