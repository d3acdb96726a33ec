"""What a room of the High Level controller proposes for one step (before the limit chain)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(slots=True)
class Proposal:
    """A room's proposed command."""

    accel_mps2: float
    """Proposed acceleration [m/s^2]."""
    mode: str
    """The trace's mode label (a mode's name, or a room's label such as ``stop-wait``)."""
    reason: str
    """Why (logged on mode changes)."""
    v_ref_mps: float = math.nan
    """The reference speed of the proposal [m/s]."""
    cross_junction: bool = False
    """Hand the crossing of an all-way stop to the simulator's right-of-way logic."""
    emergency: bool = False
    """A stop that may brake beyond the jerk limiter (a mandatory stop's terminal law)."""
