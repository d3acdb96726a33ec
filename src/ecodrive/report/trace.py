"""The per-step trace of a run: one row per simulation step, with units in the column names."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ecodrive.atomic import atomic_open

TRACE_COLUMNS: tuple[str, ...] = (
    "t_s",
    "s_m",
    "lane",
    "v_mps",
    "a_mps2",
    "jerk_mps3",
    "mode",
    "v_ref_mps",
    "speed_limit_mps",
    "grade_rad",
    "lead_id",
    "gap_m",
    "lead_speed_mps",
    "lead_accel_mps2",
    "signal_id",
    "signal_distance_m",
    "signal_state",
    "signal_time_to_switch_s",
    "stop_sign_distance_m",
    "fuel_rate_g_s",
    "fuel_rate_hbefa_g_s",
    "safety_override",
)
"""Columns of ``trajectory.csv``, in order."""


@dataclass
class ModeChange:
    """A logged change of the active mode."""

    t_s: float
    s_m: float
    from_mode: str
    to_mode: str
    reason: str


@dataclass
class Trace:
    """Rows of a run plus its event log (mode changes, safety overrides)."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    mode_changes: list[ModeChange] = field(default_factory=list)
    safety_events: list[dict[str, Any]] = field(default_factory=list)

    def append(self, row: dict[str, Any]) -> None:
        """Add one control step."""
        self.rows.append(row)

    def __len__(self) -> int:
        return len(self.rows)

    def to_pandas(self) -> pd.DataFrame:
        """The rows as a DataFrame with :data:`TRACE_COLUMNS`."""
        return pd.DataFrame(self.rows, columns=list(TRACE_COLUMNS))

    def to_csv(self, path: str | Path) -> Path:
        """Write ``trajectory.csv`` atomically."""
        with atomic_open(path, "w") as fh:
            self.to_pandas().to_csv(fh, index=False, float_format="%.6g")
        return Path(path)
