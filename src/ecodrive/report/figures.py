"""Figures of the report, drawn with matplotlib's object API on the Agg canvas (no pyplot, no global state).

``plot_eco_cruise`` is the paper's Figure 8 ("Characteristics of Arlington Route"): speed limits, traffic
light and STOP sign positions, elevation and the Eco-Cruise DP speed profile along the route.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Protocol

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.transforms import blended_transform_factory
from numpy.typing import ArrayLike

from ecodrive.route import Route
from ecodrive.units import MPH_TO_MPS

FIGURE_SIZE_IN = (11.0, 6.2)
"""Size of the Eco-Cruise figure [in]: wide enough to read 7 km of route at 150 dpi."""
FIGURE_DPI = 150
"""Resolution of saved PNGs [dots per inch]."""
SPEED_LIMIT_COLOUR = "0.15"
"""Speed-limit step line: near-black."""
PROFILE_COLOUR = "tab:blue"
"""Eco-Cruise (DP) speed profile."""
SIGNAL_COLOUR = "tab:green"
"""Traffic-light stop lines."""
STOP_COLOUR = "tab:red"
"""STOP-sign stop lines."""
ELEVATION_COLOUR = "tab:brown"
"""Elevation line and fill."""


class SpeedProfileLike(Protocol):
    """Anything with distance [m] and speed [m/s] arrays of equal length (e.g. the DP's SpeedProfile)."""

    @property
    def s_m(self) -> ArrayLike:
        """Positions along the route [m]."""
        ...

    @property
    def v_mps(self) -> ArrayLike:
        """Speed at each position [m/s]."""
        ...


def _profile_arrays(profile: SpeedProfileLike) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(profile.s_m, dtype=float)
    v = np.asarray(profile.v_mps, dtype=float)
    if s.ndim != 1 or v.ndim != 1 or s.shape != v.shape or s.size < 2:
        raise ValueError(f"profile needs 1-D s_m and v_mps of equal length >= 2, got {s.shape} and {v.shape}")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
        raise ValueError("profile s_m and v_mps must be finite")
    return s, v


def _mph(v_mps: np.ndarray) -> np.ndarray:
    return np.asarray(v_mps, dtype=float) / MPH_TO_MPS


def _mps(v_mph: np.ndarray) -> np.ndarray:
    return np.asarray(v_mph, dtype=float) * MPH_TO_MPS


def eco_cruise_figure(route: Route, profile: SpeedProfileLike, title: str | None = None) -> Figure:
    """The paper's Figure 8 as a matplotlib Figure (not attached to pyplot).

    Top panel: speed limit (step line) and DP speed profile in mph, with m/s on the right axis; traffic lights
    (solid green) and STOP signs (dashed red) as vertical lines labelled with their ids.
    Bottom panel: elevation [m].
    """
    s, v = _profile_arrays(profile)
    fig = Figure(figsize=FIGURE_SIZE_IN, layout="constrained")
    FigureCanvasAgg(fig)
    ax_v, ax_z = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3.0, 1.0]})

    bounds_m = np.concatenate([route.segment_start_m[:1], route.segment_end_m])
    limits_mph = _mph(np.append(route.segment_speed_limit_mps, route.segment_speed_limit_mps[-1]))
    ax_v.step(bounds_m, limits_mph, where="post", color=SPEED_LIMIT_COLOUR, lw=1.4, label="speed limit")
    ax_v.plot(s, _mph(v), color=PROFILE_COLOUR, lw=2.0, label="Eco-Cruise (DP)")
    top_mph = 1.18 * max(float(limits_mph.max()), float(_mph(v).max()))
    ax_v.set_ylim(0.0, top_mph)
    ax_v.set_ylabel("speed [mph]")
    ax_v.secondary_yaxis("right", functions=(_mps, _mph)).set_ylabel("speed [m/s]")
    ax_v.grid(True, color="0.9", lw=0.6)

    label_at = blended_transform_factory(ax_v.transData, ax_v.transAxes)
    marks = [(sig.id, sig.position_m, SIGNAL_COLOUR, "-") for sig in route.signals]
    marks += [(st.id, st.position_m, STOP_COLOUR, "--") for st in route.stop_signs]
    for ident, pos_m, colour, style in marks:
        for ax in (ax_v, ax_z):
            ax.axvline(pos_m, color=colour, ls=style, lw=1.3, alpha=0.85, zorder=1)
        ax_v.text(
            pos_m,
            0.985,
            ident,
            transform=label_at,
            ha="center",
            va="top",
            fontsize=9,
            color=colour,
            fontweight="bold",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": colour, "lw": 0.8},
        )

    handles, _labels = ax_v.get_legend_handles_labels()
    if route.signals:
        handles.append(Line2D([], [], color=SIGNAL_COLOUR, ls="-", lw=1.3, label="traffic light"))
    if route.stop_signs:
        handles.append(Line2D([], [], color=STOP_COLOUR, ls="--", lw=1.3, label="STOP sign"))
    ax_v.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        ncols=len(handles),
        fontsize=9,
        frameon=False,
    )

    elev_m = route.boundary_elevation_m
    floor_m = float(elev_m.min()) - 0.15 * max(float(np.ptp(elev_m)), 1.0)
    ax_z.fill_between(bounds_m, elev_m, floor_m, color=ELEVATION_COLOUR, alpha=0.25, lw=0)
    ax_z.plot(bounds_m, elev_m, color=ELEVATION_COLOUR, lw=1.5)
    ax_z.set_ylim(floor_m, float(elev_m.max()) + 0.15 * max(float(np.ptp(elev_m)), 1.0))
    ax_z.set_ylabel("elevation [m]")
    ax_z.set_xlabel("distance along the route [m]")
    ax_z.set_xlim(0.0, max(route.length_m, float(s.max())))
    ax_z.grid(True, color="0.9", lw=0.6)

    if title is None:
        title = f"Eco-Cruise speed profile: {route.name} ({route.length_m:,.0f} m)"
    fig.suptitle(title)
    return fig


def save_png_atomically(fig: Figure, path: str | Path, dpi: int = FIGURE_DPI) -> Path:
    """Render ``fig`` to a temporary PNG beside ``path``, then rename it over ``path`` (never half a file)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format="png", dpi=dpi)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return target


def plot_eco_cruise(
    route: Route, profile: SpeedProfileLike, path: str | Path, title: str | None = None
) -> Path:
    """Draw the Eco-Cruise figure (the paper's Figure 8) of ``route`` and ``profile``; save it as a PNG."""
    return save_png_atomically(eco_cruise_figure(route, profile, title), path)
