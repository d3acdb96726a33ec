"""The cases of the study: the paper's five (Table 1) and the peers and baselines around them.

A case says who drives the ego (ecodrive's high-level controller or SUMO's own driver), which modes the controller
may use, and whether it runs with the scenario's traffic. Look cases up by name or number with :func:`get_case`.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Literal

from ecodrive.control.following import CarFollowing
from ecodrive.errors import UsageError


@dataclass(frozen=True)
class GlosaOptions:
    """SUMO's GLOSA device on a SUMO-driven ego (``device.glosa.*``)."""

    range_m: float = 300.0
    """Range within which the device uses the signal's timing [m] (SUMO's default is 100 m)."""
    min_speed_mps: float = 5.0
    """Lowest speed the device slows down to [m/s]."""


@dataclass(frozen=True)
class Case:
    """One way of driving the ego."""

    name: str
    """Registry name, e.g. ``"v2i"``."""
    number: int | None
    """The paper's case number (Table 1), or 0 for the human baseline, ``None`` for the extra rows."""
    title: str
    """Human-readable name (the paper's "Simulation Scenario Name")."""
    with_traffic: bool
    """Whether the case runs with the scenario's traffic (the paper's cases 1 and 2 run without)."""
    driver: Literal["ecodrive", "sumo"] = "ecodrive"
    """Who drives the ego."""
    stop_at_all_signals: bool = False
    """Eco-Cruise profile stops at every signal (the paper's case 1) instead of using SPaT."""
    v2i: bool = False
    """Pass-at-Green, Eco-Approach/Departure at signals and Eco-Stop at STOP signs."""
    car_following: CarFollowing | None = None
    """Car-following mode when a lead is close: one fixed mode, or ``"auto"`` (Figure 7's choice by the lead)."""
    lane_change: bool = False
    """Lane Change mode for erratic or slow leaders."""
    sumo_car_follow_model: str | None = None
    """For a SUMO-driven ego: SUMO's car-following model."""
    glosa: GlosaOptions | None = None
    """For a SUMO-driven ego: SUMO's GLOSA device."""


CASES: dict[str, Case] = {
    c.name: c
    for c in (
        Case("human", 0, "SUMO's default driver (Krauss) with traffic", with_traffic=True, driver="sumo"),
        Case(
            "eco-cruise",
            1,
            "Eco-Cruise only (no traffic, vehicle stops at all traffic lights)",
            with_traffic=False,
            stop_at_all_signals=True,
        ),
        Case("v2i", 2, "Eco-Cruise with Eco-Stop and PaG (no traffic)", with_traffic=False, v2i=True),
        Case(
            "acc",
            3,
            "Eco-Cruise with Eco-Stop and PaG and ACC",
            with_traffic=True,
            v2i=True,
            car_following="acc",
        ),
        Case(
            "cacc",
            4,
            "Eco-Cruise with Eco-Stop and PaG and CACC",
            with_traffic=True,
            v2i=True,
            car_following="cacc",
        ),
        Case(
            "eco-cacc",
            5,
            "Eco-Cruise with Eco-Stop and PaG and Eco-CACC",
            with_traffic=True,
            v2i=True,
            car_following="eco-cacc",
        ),
        Case(
            "eco-cacc-lc",
            None,
            "Eco-Cruise with Eco-Stop, PaG, Eco-CACC and Lane Change (Figure 7)",
            with_traffic=True,
            v2i=True,
            car_following="auto",
            lane_change=True,
        ),
        Case(
            "sumo-glosa",
            None,
            "SUMO's GLOSA device on SUMO's default driver (no traffic)",
            with_traffic=False,
            driver="sumo",
            glosa=GlosaOptions(),
        ),
        Case(
            "sumo-cacc",
            None,
            "SUMO's CACC car-following model with traffic",
            with_traffic=True,
            driver="sumo",
            sumo_car_follow_model="CACC",
        ),
    )
}
"""Every case by name."""

DEFAULT_REFERENCE = "acc"
"""The reference case of the fuel reductions: the paper's case 3 (Table 1 reports reductions with respect to it)."""

PAPER_CASES: tuple[str, ...] = ("eco-cruise", "v2i", "acc", "cacc", "eco-cacc")
"""The paper's five cases, in Table 1's order."""


def get_case(name_or_number: str | int) -> Case:
    """A case by registry name or by its number (``"2"`` or ``2`` is ``v2i``)."""
    key = str(name_or_number).strip()
    if key.lstrip("-").isdigit():
        for c in CASES.values():
            if c.number == int(key):
                return c
        numbers = sorted(c.number for c in CASES.values() if c.number is not None)
        raise UsageError(f"unknown case number {key} (known: {', '.join(map(str, numbers))})")
    if key in CASES:
        return CASES[key]
    close = difflib.get_close_matches(key, list(CASES), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    raise UsageError(f"unknown case {key!r}{hint} (known: {', '.join(CASES)})")
