"""SpeedProfile: a speed-vs-distance profile with its times, accelerations and fuel (the DP's output)."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, overload

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import pandas as pd

COLUMNS = ("s_m", "v_mps", "t_s", "a_mps2", "fuel_rate_g_s", "fuel_cum_g")
"""Column order of :meth:`SpeedProfile.to_pandas` and :meth:`SpeedProfile.to_csv`."""


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """Speeds at the nodes ``s_m[0] < s_m[1] < ...`` with constant acceleration between consecutive nodes.

    Node arrays have one value per node. ``a_mps2[k]`` and ``fuel_rate_g_s[k]`` are the (constant)
    acceleration and fuel rate of the stage from ``s_m[k]`` to ``s_m[k + 1]``; the last entry repeats the last
    stage's value. Mandatory stops add no dwell time: ``t_s`` is driving time only (the runner waits at a red
    light or a STOP sign).
    """

    s_m: np.ndarray
    """Node positions along the route [m]."""
    v_mps: np.ndarray
    """Speed at each node [m/s]."""
    t_s: np.ndarray
    """Driving time from the first node [s]."""
    a_mps2: np.ndarray
    """Acceleration of the stage starting at each node [m/s^2]."""
    fuel_rate_g_s: np.ndarray
    """Fuel rate of the stage starting at each node (the fuel model at the stage's mean speed) [g/s]."""
    fuel_cum_g: np.ndarray
    """Fuel used from the first node [g]."""
    stop_positions_m: tuple[float, ...] = ()
    """Mandatory stops (speed 0) the profile obeys [m]."""
    time_weight_g_per_s: float = 0.0
    """Time weight ``w`` of the cost ``fuel + w x time`` the profile was optimised or evaluated with [g/s]."""
    label: str = "eco-cruise"
    """What the profile is (e.g. ``eco-cruise``, ``drive-at-limit``)."""

    def __post_init__(self) -> None:
        arrays = {name: np.array(getattr(self, name), dtype=np.float64) for name in COLUMNS}
        n = arrays["s_m"].shape
        if arrays["s_m"].ndim != 1 or n[0] < 2:
            raise ValueError("a SpeedProfile needs at least two nodes")
        for name, arr in arrays.items():
            if arr.shape != n:
                raise ValueError(f"{name} has shape {arr.shape}, expected {n}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} holds non-finite values")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(np.diff(arrays["s_m"]) <= 0):
            raise ValueError("s_m must be strictly increasing")
        if np.any(arrays["v_mps"] < 0):
            raise ValueError("v_mps must be >= 0")
        object.__setattr__(self, "stop_positions_m", tuple(float(x) for x in self.stop_positions_m))

    # -- totals
    # ---------------------------------------------------------------------------------------------------

    @property
    def fuel_g(self) -> float:
        """Total fuel [g]."""
        return float(self.fuel_cum_g[-1])

    @property
    def trip_time_s(self) -> float:
        """Driving time from the first to the last node, without waits [s]."""
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def cost(self) -> float:
        """The DP's objective ``fuel + w x trip time`` [g]."""
        return self.fuel_g + self.time_weight_g_per_s * self.trip_time_s

    @property
    def length_m(self) -> float:
        """Distance covered [m]."""
        return float(self.s_m[-1] - self.s_m[0])

    @property
    def mean_speed_mps(self) -> float:
        """Distance over driving time [m/s]."""
        return self.length_m / self.trip_time_s

    # -- interpolation (satisfies ecodrive.control.types.SpeedReference)
    # ---------------------------------------------

    def _stage(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.s_m, s, side="right") - 1, 0, len(self.s_m) - 2)

    @overload
    def speed_at(self, s_m: float) -> float: ...
    @overload
    def speed_at(self, s_m: np.ndarray) -> np.ndarray: ...
    def speed_at(self, s_m: float | ArrayLike) -> float | np.ndarray:
        """Speed at a position [m/s]: exact for constant acceleration (``v^2`` is linear in ``s``); the end
        speeds outside the profile."""
        if isinstance(s_m, float | int):
            return self._speed_scalar(float(s_m))
        s = np.asarray(s_m, dtype=np.float64)
        out = np.sqrt(np.maximum(np.interp(s, self.s_m, self.v_mps * self.v_mps), 0.0))
        return float(out) if out.ndim == 0 else out

    def _speed_scalar(self, s: float) -> float:
        cache = self.__dict__.get("_lists")
        if cache is None:
            cache = (self.s_m.tolist(), (self.v_mps * self.v_mps).tolist(), self.a_mps2.tolist())
            object.__setattr__(self, "_lists", cache)
        xs, v2, _ = cache
        if s <= xs[0]:
            return math.sqrt(max(v2[0], 0.0))
        if s >= xs[-1]:
            return math.sqrt(max(v2[-1], 0.0))
        i = bisect.bisect_right(xs, s) - 1
        f = (s - xs[i]) / (xs[i + 1] - xs[i])
        return math.sqrt(max(v2[i] + f * (v2[i + 1] - v2[i]), 0.0))

    @overload
    def accel_at(self, s_m: float) -> float: ...
    @overload
    def accel_at(self, s_m: np.ndarray) -> np.ndarray: ...
    def accel_at(self, s_m: float | ArrayLike) -> float | np.ndarray:
        """Acceleration of the stage holding a position [m/s^2] (a node belongs to the stage it starts; the
        last node to the last stage); 0 outside the profile."""
        s = np.asarray(s_m, dtype=np.float64)
        out = self.a_mps2[self._stage(s)]
        out = np.where((s < self.s_m[0]) | (s > self.s_m[-1]), 0.0, out)
        return float(out) if out.ndim == 0 else out

    @overload
    def time_at(self, s_m: float) -> float: ...
    @overload
    def time_at(self, s_m: np.ndarray) -> np.ndarray: ...
    def time_at(self, s_m: float | ArrayLike) -> float | np.ndarray:
        """Driving time at which the profile reaches a position [s] (constant acceleration within a stage);
        clamped to the profile's ends."""
        s = np.clip(np.asarray(s_m, dtype=np.float64), self.s_m[0], self.s_m[-1])
        k = self._stage(s)
        v0 = self.v_mps[k]
        v = np.sqrt(np.maximum(np.interp(s, self.s_m, self.v_mps * self.v_mps), 0.0))
        vsum = v0 + v
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(vsum > 0, 2.0 * (s - self.s_m[k]) / np.where(vsum > 0, vsum, 1.0), 0.0)
        out = self.t_s[k] + dt
        return float(out) if out.ndim == 0 else out

    # -- export
    # ---------------------------------------------------------------------------------------------------

    def to_pandas(self) -> pd.DataFrame:
        """One row per node: s_m, v_mps, t_s, a_mps2, fuel_rate_g_s, fuel_cum_g."""
        import pandas as pd

        return pd.DataFrame({name: np.array(getattr(self, name)) for name in COLUMNS})

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`to_pandas` as CSV atomically (a temporary file in the same folder, then
        ``os.replace``), so an interrupted write leaves the previous file or none, never half a file."""
        from ecodrive.atomic import atomic_open

        target = Path(path)
        frame = self.to_pandas()
        with atomic_open(target, "w") as fh:
            frame.to_csv(fh, index=False, float_format="%.9g")
        return target
