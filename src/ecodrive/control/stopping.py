"""Stopping at a line: the terminal law shared by every mode that has to stop (red light, STOP sign, route end)."""

from __future__ import annotations

STOP_TARGET_BEFORE_LINE_M = 0.25
"""The ego aims to stop with its front this far before the stop line (within the 0.5 m tolerance) [m]."""
MIN_STOP_ROOM_M = 0.05
"""With less room than this to the stop target, a stop is asked for within one period (no division by a
vanishing distance) [m]."""


def stopped_at_line(
    speed_mps: float, distance_to_line_m: float, stopped_speed_mps: float, zone_m: float
) -> bool:
    """Whether the ego stands still (below ``stopped_speed_mps``) with its front within ``zone_m`` before a
    line."""
    return speed_mps < stopped_speed_mps and 0.0 <= distance_to_line_m <= zone_m


def stop_accel_mps2(speed_mps: float, distance_to_line_m: float, dt_s: float = 0.1) -> float:
    """Constant deceleration that stops the ego ``STOP_TARGET_BEFORE_LINE_M`` before the line [m/s^2] (<= 0).

    Past the target point it asks for the full stop within one control period ``dt_s`` (the vehicle's brake
    limit then applies).
    """
    d = distance_to_line_m - STOP_TARGET_BEFORE_LINE_M
    if speed_mps <= 0.0:
        return 0.0
    if d <= 0.02:
        return -speed_mps / dt_s
    return -(speed_mps * speed_mps) / (2.0 * d)


def braking_distance_m(speed_mps: float, decel_mps2: float) -> float:
    """Distance to stop from a speed at a constant deceleration [m]."""
    return speed_mps * speed_mps / (2.0 * decel_mps2)
