"""Unit conversions used across ecodrive (exact factors)."""

MPH_TO_MPS = 0.44704
"""Miles per hour to metres per second (exact, 1609.344 m / 3600 s)."""
KMH_TO_MPS = 1.0 / 3.6
"""Kilometres per hour to metres per second."""
GRAVITY_MPS2 = 9.80665
"""Standard gravity [m/s^2]."""
LITRE_PER_100KM_PER_MPG = 235.214583
"""L/100 km = 235.214583 / mpg (US gallons)."""


def mph_to_mps(v_mph: float) -> float:
    """Convert [mph] to [m/s]."""
    return v_mph * MPH_TO_MPS


def kmh_to_mps(v_kmh: float) -> float:
    """Convert [km/h] to [m/s]."""
    return v_kmh * KMH_TO_MPS


def l_per_100km_to_mpg(l_per_100km: float) -> float:
    """Convert fuel consumption [L/100 km] to fuel economy [mpg, US]."""
    return LITRE_PER_100KM_PER_MPG / l_per_100km
