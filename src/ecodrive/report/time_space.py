"""A time-space diagram of any runs over the signals' red, yellow and green phases (and the STOP signs)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.transforms import blended_transform_factory

from ecodrive.report.figure_kit import (
    RUN_COLOURS,
    SIGNAL_LINE_COLOUR,
    SIGNAL_STATE_COLOURS,
    STOP_SIGN_COLOUR,
    WIDE_FIGURE_SIZE_IN,
    check_trace,
    new_figure,
    signal_phases,
)
from ecodrive.report.figures import save_png_atomically
from ecodrive.route import Route


def time_space_figure(
    route: Route,
    runs: Mapping[str, pd.DataFrame],
    t_window: tuple[float, float] | None = None,
    *,
    title: str | None = None,
) -> Figure:
    """A time-space diagram as a matplotlib Figure (not attached to pyplot).

    Each run's position against time; each signal's phases as a bar at its stop line coloured green, amber or red
    over time; STOP signs as dashed dark-red lines. ``t_window`` (start, end) [s] zooms on a time range (the
    positions shown follow the runs within it); by default the whole of every run is shown.
    """
    if not runs:
        raise ValueError("runs: need at least one trace")
    for name, df in runs.items():
        check_trace(df, ("t_s", "s_m"), f"run {name!r}")
    t_lo = min(float(df["t_s"].min()) for df in runs.values())
    t_hi = max(float(df["t_s"].max()) for df in runs.values())
    if t_window is not None:
        t0, t1 = float(t_window[0]), float(t_window[1])
        if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
            raise ValueError(f"t_window: need finite (start, end) with end > start, got {t_window!r}")
    else:
        pad = 0.01 * (t_hi - t_lo)
        t0, t1 = t_lo - pad, t_hi + pad

    fig = new_figure((WIDE_FIGURE_SIZE_IN[0], 8.0))
    ax = fig.subplots()
    s_lo, s_hi = np.inf, -np.inf
    for k, (name, df) in enumerate(runs.items()):
        t = df["t_s"].to_numpy(float)
        s = df["s_m"].to_numpy(float)
        ax.plot(t, s, color=RUN_COLOURS[k % len(RUN_COLOURS)], lw=1.7, label=name, zorder=3)
        inside = (t >= t0) & (t <= t1)
        if inside.any():
            s_lo, s_hi = min(s_lo, float(s[inside].min())), max(s_hi, float(s[inside].max()))
    if not np.isfinite(s_lo):
        s_lo, s_hi = 0.0, route.length_m
    if t_window is None:
        s_lo, s_hi = min(s_lo, 0.0), max(s_hi, route.length_m)
    pad_m = max(0.04 * (s_hi - s_lo), 20.0)
    ax.set_ylim(s_lo - pad_m, s_hi + pad_m)
    ax.set_xlim(t0, t1)

    bar_lw = 5.0
    right = blended_transform_factory(ax.transAxes, ax.transData)
    for sig in route.signals:
        phases = signal_phases(sig, t0, t1)
        segments = [[(a, sig.position_m), (b, sig.position_m)] for a, b, _ in phases]
        ax.add_collection(
            LineCollection(
                segments,
                colors=[SIGNAL_STATE_COLOURS[state] for _, _, state in phases],
                linewidths=bar_lw,
                capstyle="butt",
                zorder=2,
            )
        )
        _side_label(ax, sig.position_m, sig.id, SIGNAL_LINE_COLOUR, right)
    for st in route.stop_signs:
        ax.axhline(st.position_m, color=STOP_SIGN_COLOUR, ls="--", lw=1.3, zorder=2)
        _side_label(ax, st.position_m, st.id, STOP_SIGN_COLOUR, right)

    handles, _ = ax.get_legend_handles_labels()
    if route.signals:
        handles += [
            Line2D([], [], color=SIGNAL_STATE_COLOURS[s], lw=bar_lw, label=f"signal {name}")
            for s, name in (("G", "green"), ("Y", "yellow"), ("R", "red"))
        ]
    if route.stop_signs:
        handles.append(Line2D([], [], color=STOP_SIGN_COLOUR, ls="--", lw=1.3, label="STOP sign"))
    ax.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        ncols=min(len(handles), 6),
        fontsize=9,
        frameon=False,
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance along the route [m]")
    ax.grid(True, color="0.92", lw=0.6, zorder=0)
    fig.suptitle(title or f"Time-space diagram: {route.name}")
    return fig


def _side_label(ax: Axes, y: float, text: str, colour: str, transform: object) -> None:
    """Label a horizontal line just right of the axes, if the line is in view."""
    lo, hi = ax.get_ylim()
    if lo <= y <= hi:
        ax.text(
            1.005,
            y,
            text,
            transform=transform,
            ha="left",
            va="center",
            fontsize=9,
            color=colour,
            fontweight="bold",
        )


def plot_time_space(
    route: Route,
    runs: Mapping[str, pd.DataFrame],
    path: str | Path,
    t_window: tuple[float, float] | None = None,
    *,
    title: str | None = None,
) -> Path:
    """Draw a time-space diagram of ``runs`` (label -> trace, see :func:`time_space_figure`); save it as a PNG."""
    return save_png_atomically(time_space_figure(route, runs, t_window, title=title), path)
