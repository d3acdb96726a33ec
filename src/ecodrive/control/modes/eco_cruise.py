"""Eco-Cruise: follow the fuel-optimal, route-dependent DP speed profile (the paper's default mode)."""

from __future__ import annotations

from dataclasses import dataclass

from ecodrive.control.types import (
    NO_CONTEXT,
    ControllerParams,
    Decision,
    ModeContext,
    Observation,
    SpeedReference,
)


@dataclass(frozen=True)
class EcoCruiseParams:
    """Tracking of the distance-indexed reference."""

    preview_time_s: float = 0.5
    """The acceleration aims at the reference speed this far ahead (in time at the current speed) [s]."""
    min_preview_m: float = 0.5
    """Smallest preview distance, so the ego can start from rest [m]."""


def track_speed_accel(v_mps: float, v_target_mps: float, distance_m: float) -> float:
    """Constant acceleration that reaches ``v_target_mps`` after ``distance_m`` from speed ``v_mps`` [m/s^2]."""
    return (v_target_mps * v_target_mps - v_mps * v_mps) / (2.0 * max(distance_m, 1e-3))


class EcoCruise:
    """Recommends the Eco-Cruise speed at the ego's position and the acceleration that tracks it."""

    name = "eco-cruise"

    def __init__(
        self, reference: SpeedReference, params: ControllerParams, tracking: EcoCruiseParams | None = None
    ) -> None:
        self.reference = reference
        self.params = params
        self.tracking = tracking or EcoCruiseParams()

    def reset(self) -> None:
        """Eco-Cruise keeps no state."""

    def preview_m(self, speed_mps: float) -> float:
        """Preview distance at a speed [m]."""
        return max(speed_mps * self.tracking.preview_time_s, self.tracking.min_preview_m)

    def decide(self, obs: Observation, ctx: ModeContext = NO_CONTEXT) -> Decision:
        """Track the reference; ``ctx.horizon_m`` caps the preview (e.g. at the next stop line)."""
        d = self.preview_m(obs.speed_mps)
        horizon_m = ctx.horizon_m
        if horizon_m is not None:
            d = max(min(d, horizon_m), 1e-3)
        v_target = float(self.reference.speed_at(obs.s_m + d))
        a = track_speed_accel(obs.speed_mps, v_target, d)
        a = min(max(a, -self.params.comfort_decel_mps2), self.params.comfort_accel_mps2)
        return Decision(accel_mps2=a, speed_mps=float(self.reference.speed_at(obs.s_m)), reason="DP profile")
