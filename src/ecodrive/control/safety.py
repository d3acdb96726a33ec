"""The safety layer beneath every mode: it never lets the ego close below a safe distance to the lead.

Criterion (Gipps 1981, "A behavioural car-following model for computer simulation", Transp. Res. B 15; the
same worst case as RSS, Shalev-Shwartz et al. 2017): the ego must always be able to stop behind the lead with
a margin of ``standstill_margin_m`` even if the lead brakes at ``lead_brake_decel_mps2`` from now on, the ego
reacting only after ``reaction_time_s`` and then braking at its own limit ``b``
(``VehicleParams.max_brake_decel_mps2``). The safe gap is

    d_safe(v, v_lead) = d0 + v tau + v^2 / (2 b) - v_lead^2 / (2 b_lead)

and the largest admissible speed at the end of the next control period ``dt`` solves

    (v + v') dt / 2 + v' tau + v'^2 / (2 b) = gap + v_lead^2 / (2 b_lead) - d0.

The mode's acceleration passes unchanged when it keeps the end-of-period speed at or below that bound;
otherwise it is replaced by ``(v' - v) / dt``, never below ``-b``. If the bound holds at one step, braking at
``b`` keeps it at the next (Gipps' argument), so the ego never hits a lead that brakes no harder than
``b_lead``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ecodrive.control.types import ControllerParams, Observation
from ecodrive.vehicle.params import VehicleParams

SafetyCause = Literal["", "gap_below_safe_distance", "non_finite_command"]
"""Why the safety layer overrode the mode ("" when it did not)."""


@dataclass(frozen=True)
class SafetyParams:
    """Assumptions of the safe-distance criterion."""

    reaction_time_s: float | None = None
    """Delay before the ego's braking takes effect; ``None`` = one control period (the command computed now
    applies over the next period) [s]."""
    standstill_margin_m: float = 2.0
    """Gap left when both have stopped [m]."""
    lead_brake_decel_mps2: float | None = None
    """Hardest braking assumed of the lead (positive); ``None`` = the ego's own limit, i.e. a lead of the same
    class on the same road surface [m/s^2]."""

    def __post_init__(self) -> None:
        if self.reaction_time_s is not None and not self.reaction_time_s >= 0:
            raise ValueError(f"reaction_time_s must be >= 0, got {self.reaction_time_s!r}")
        if not self.standstill_margin_m >= 0:
            raise ValueError(f"standstill_margin_m must be >= 0, got {self.standstill_margin_m!r}")
        if self.lead_brake_decel_mps2 is not None and not self.lead_brake_decel_mps2 > 0:
            raise ValueError(f"lead_brake_decel_mps2 must be positive, got {self.lead_brake_decel_mps2!r}")


@dataclass(frozen=True)
class SafetyResult:
    """The acceleration to apply and whether (and why) the safety layer replaced the mode's."""

    accel_mps2: float
    """Acceleration to command [m/s^2]."""
    overridden: bool
    """True when the mode's acceleration was replaced."""
    cause: SafetyCause = ""
    """Why it was replaced ("" when not)."""
    safe_gap_m: float = math.inf
    """The safe distance to the lead at the current speeds (inf without a lead) [m]."""
    proposed_accel_mps2: float = 0.0
    """The mode's acceleration [m/s^2]."""


def safe_gap_m(
    speed_mps: float,
    lead_speed_mps: float,
    reaction_time_s: float,
    brake_decel_mps2: float,
    lead_brake_decel_mps2: float,
    standstill_margin_m: float,
) -> float:
    """d0 + v tau + v^2 / (2 b) - v_lead^2 / (2 b_lead): the gap needed to stop behind a lead braking at
    b_lead [m]."""
    v = max(0.0, speed_mps)
    vl = max(0.0, lead_speed_mps)
    return (
        standstill_margin_m
        + v * reaction_time_s
        + v * v / (2.0 * brake_decel_mps2)
        - vl * vl / (2.0 * lead_brake_decel_mps2)
    )


def max_safe_speed_mps(
    gap_m: float,
    speed_mps: float,
    lead_speed_mps: float,
    dt_s: float,
    reaction_time_s: float,
    brake_decel_mps2: float,
    lead_brake_decel_mps2: float,
    standstill_margin_m: float,
) -> float:
    """Largest speed at the end of the next period from which the ego can still stop behind the lead's
    worst-case stopping point with the margin (may be below the speed reachable by braking at the limit)
    [m/s]."""
    vl = max(0.0, lead_speed_mps)
    room = gap_m + vl * vl / (2.0 * lead_brake_decel_mps2) - standstill_margin_m
    # v'^2 / (2 b) + v' (dt / 2 + tau) + (v dt / 2 - room) = 0
    qa = 1.0 / (2.0 * brake_decel_mps2)
    qb = 0.5 * dt_s + reaction_time_s
    qc = 0.5 * max(0.0, speed_mps) * dt_s - room
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return -math.inf
    return (-qb + math.sqrt(disc)) / (2.0 * qa)


class SafetyLayer:
    """Clamp a mode's acceleration so that the ego can always stop behind its lead (module docstring)."""

    def __init__(
        self, controller: ControllerParams, vehicle: VehicleParams, params: SafetyParams | None = None
    ) -> None:
        self.controller = controller
        self.vehicle = vehicle
        self.params = params if params is not None else SafetyParams()

    @property
    def brake_decel_mps2(self) -> float:
        """The ego's braking limit [m/s^2]."""
        return self.vehicle.max_brake_decel_mps2

    @property
    def reaction_time_s(self) -> float:
        """Reaction delay assumed for the ego [s]."""
        tau = self.params.reaction_time_s
        return self.controller.control_period_s if tau is None else tau

    @property
    def lead_brake_decel_mps2(self) -> float:
        """Hardest braking assumed of the lead [m/s^2]."""
        b = self.params.lead_brake_decel_mps2
        return self.vehicle.max_brake_decel_mps2 if b is None else b

    def safe_gap_m(self, speed_mps: float, lead_speed_mps: float) -> float:
        """The safe distance at these speeds [m]."""
        return safe_gap_m(
            speed_mps,
            lead_speed_mps,
            self.reaction_time_s,
            self.brake_decel_mps2,
            self.lead_brake_decel_mps2,
            self.params.standstill_margin_m,
        )

    def apply(self, obs: Observation, proposed_accel_mps2: float) -> SafetyResult:
        """The acceleration to command given the mode's proposal."""
        b = self.brake_decel_mps2
        if not math.isfinite(proposed_accel_mps2):
            return SafetyResult(-b, True, "non_finite_command", proposed_accel_mps2=proposed_accel_mps2)
        lead = obs.lead
        if lead is None:
            return SafetyResult(proposed_accel_mps2, False, proposed_accel_mps2=proposed_accel_mps2)
        dt = self.controller.control_period_s
        d_safe = self.safe_gap_m(obs.speed_mps, lead.speed_mps)
        v_max = max_safe_speed_mps(
            lead.gap_m,
            obs.speed_mps,
            lead.speed_mps,
            dt,
            self.reaction_time_s,
            b,
            self.lead_brake_decel_mps2,
            self.params.standstill_margin_m,
        )
        a_max = (v_max - obs.speed_mps) / dt
        # A proposal that stops the car within the period is always admissible (the speed cannot go below
        # zero).
        if proposed_accel_mps2 <= a_max or obs.speed_mps + proposed_accel_mps2 * dt <= 0.0:
            return SafetyResult(proposed_accel_mps2, False, "", d_safe, proposed_accel_mps2)
        return SafetyResult(max(-b, a_max), True, "gap_below_safe_distance", d_safe, proposed_accel_mps2)
