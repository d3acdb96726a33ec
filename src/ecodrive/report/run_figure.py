"""The figure of one run, in the style of the paper's Figures 11-14: what the ego did and why.

Top panel, against distance: the ego's speed, its reference (``v_ref_mps``, the speed the active mode aims for) and
the speed limit, the traffic lights' stop lines (solid green) and the STOP signs (dashed dark red), labelled with
their ids. Bottom panel, against time: the same speeds, the times the ego crossed each stop line and, along the
top of the panel, the state of the next traffic light ahead (the trace's ``signal_state``: green, yellow or red).
Along the bottom of both panels a coloured band shows the active mode (the trace's ``mode``).

:func:`run_figure` takes the run's trace as a DataFrame (the columns of
:data:`ecodrive.report.trace.TRACE_COLUMNS`) and the Route; :func:`plot_run` also saves a PNG atomically;
:func:`run_title` is the title from the run's summary. ``ecodrive.sim.runner.RunResult.plot`` calls them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory

from ecodrive.report.figure_kit import (
    EGO_COLOUR,
    SIGNAL_LINE_COLOUR,
    SIGNAL_STATE_COLOURS,
    SPEED_LIMIT_COLOUR,
    STOP_SIGN_COLOUR,
    WIDE_FIGURE_SIZE_IN,
    check_trace,
    crossing_time_s,
    id_label,
    mode_colours,
    mode_order,
    mph,
    new_figure,
    speed_axes,
    step_length_s,
)
from ecodrive.report.figures import save_png_atomically
from ecodrive.route import Route

REQUIRED_RUN_COLUMNS: tuple[str, ...] = ("t_s", "s_m", "v_mps", "v_ref_mps", "speed_limit_mps", "mode")
"""Trace columns the run figure needs (``signal_state`` is drawn when present)."""
REFERENCE_COLOUR = "0.35"
"""The mode's reference speed (dotted)."""
MODE_BAND = (0.0, 0.06)
"""Bottom and top of the mode band, as fractions of each panel's height (below zero speed)."""
SIGNAL_BAND = (0.94, 1.0)
"""Bottom and top of the signal-state band along the top of the time panel, as fractions of its height."""
SIGNAL_BAND_HATCH = "////"
"""Hatching of the signal-state band, which tells it from the mode band (some colours are alike: PaG's green,
Eco-Stop's red)."""
MODE_BAND_GID = "mode-band"
"""``gid`` of the mode bands' artists (one per panel)."""
SIGNAL_BAND_GID = "signal-state-band"
"""``gid`` of the signal-state band's artist."""


def _runs(values: np.ndarray) -> list[tuple[int, int, str]]:
    """Consecutive equal values as (first row, last row + 1, value)."""
    change = np.nonzero(values[1:] != values[:-1])[0] + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(values)]])
    return [(int(a), int(b), str(values[a])) for a, b in zip(starts, ends, strict=True)]


def _band(
    ax: Axes,
    x: np.ndarray,
    x_end: float,
    values: np.ndarray,
    colours: dict[str, str],
    y: tuple[float, float],
    gid: str,
    hatch: str | None = None,
) -> None:
    """A band of coloured spans along the axes: each run of equal ``values`` from its first x to the next run's."""
    edges = np.append(x, x_end)
    spans: list[tuple[float, float]] = []
    faces: list[str] = []
    for a, b, value in _runs(values):
        if value not in colours:
            continue
        spans.append((float(edges[a]), float(edges[b] - edges[a])))
        faces.append(colours[value])
    if not spans:
        return
    at = blended_transform_factory(ax.transData, ax.transAxes)
    bars = ax.broken_barh(
        spans,
        (y[0], y[1] - y[0]),
        facecolors=faces,
        edgecolor="white",
        lw=0,
        hatch=hatch,
        transform=at,
        zorder=4,
    )
    bars.set_gid(gid)


def _speed_lines(
    ax: Axes, x: np.ndarray, df: pd.DataFrame, limit_x: np.ndarray, limit_mph: np.ndarray
) -> None:
    ax.plot(limit_x, limit_mph, color=SPEED_LIMIT_COLOUR, lw=1.2, drawstyle="steps-post", label="speed limit")
    ax.plot(
        x, mph(df["v_ref_mps"].to_numpy(float)), color=REFERENCE_COLOUR, lw=1.0, ls=":", label="reference"
    )
    ax.plot(x, mph(df["v_mps"].to_numpy(float)), color=EGO_COLOUR, lw=1.8, label="ego speed")


def run_figure(df: pd.DataFrame, route: Route | None = None, *, title: str | None = None) -> Figure:
    """The figure of one run as a matplotlib Figure (not attached to pyplot); see the module's description.

    Without ``route`` the speed limit comes from the trace and no signal or STOP sign is drawn.
    """
    check_trace(df, REQUIRED_RUN_COLUMNS, "run trace")
    t = df["t_s"].to_numpy(float)
    s = df["s_m"].to_numpy(float)
    dt = step_length_s(df)
    modes = df["mode"].fillna("").astype(str).to_numpy()
    order = mode_order(modes)
    colours = mode_colours(order)

    fig = new_figure((WIDE_FIGURE_SIZE_IN[0], 8.6))
    ax_s, ax_t = fig.subplots(2, 1)

    if route is not None:
        limit_s = np.concatenate([route.segment_start_m[:1], route.segment_end_m])
        limit_v = np.append(route.segment_speed_limit_mps, route.segment_speed_limit_mps[-1])
    else:
        limit_s, limit_v = s, df["speed_limit_mps"].to_numpy(float)
    _speed_lines(ax_s, s, df, limit_s, mph(limit_v))
    _speed_lines(ax_t, t, df, t, mph(df["speed_limit_mps"].to_numpy(float)))
    finite = [
        mph(x) for x in (df["v_mps"], df["v_ref_mps"], limit_v) if np.any(np.isfinite(np.asarray(x, float)))
    ]
    top = 1.22 * max(float(np.nanmax(x)) for x in finite)
    bottom = -top * MODE_BAND[1] / (1.0 - MODE_BAND[1])  # the mode band lies below zero speed
    for ax in (ax_s, ax_t):
        ax.set_ylim(bottom, top)
        speed_axes(ax)
        ax.axhline(0.0, color="0.6", lw=0.6, zorder=0.5)

    _band(ax_s, s, float(s[-1]), modes, colours, MODE_BAND, MODE_BAND_GID)
    _band(ax_t, t, float(t[-1] + dt), modes, colours, MODE_BAND, MODE_BAND_GID)
    has_states = "signal_state" in df.columns and bool(df["signal_state"].fillna("").astype(str).ne("").any())
    if has_states:
        states = df["signal_state"].fillna("").astype(str).to_numpy()
        _band(
            ax_t,
            t,
            float(t[-1] + dt),
            states,
            SIGNAL_STATE_COLOURS,
            SIGNAL_BAND,
            SIGNAL_BAND_GID,
            SIGNAL_BAND_HATCH,
        )

    if route is not None:
        _mark_stop_lines(ax_s, ax_t, route, df)

    ax_s.set_xlabel("distance along the route [m]")
    ax_s.set_xlim(0.0, max(route.length_m if route is not None else 0.0, float(s.max())))
    ax_t.set_xlabel("time [s]")
    ax_t.set_xlim(float(t[0]), float(t[-1] + dt))
    ax_s.set_title("against distance", fontsize=10, loc="left")
    ax_t.set_title("against time", fontsize=10, loc="left")

    fig.legend(
        handles=_legend_handles(ax_s, route, order, colours, has_states),
        loc="outside right upper",
        fontsize=8.5,
        frameon=False,
    )
    fig.suptitle(title or "ecodrive run")
    return fig


def _mark_stop_lines(ax_s: Axes, ax_t: Axes, route: Route, df: pd.DataFrame) -> None:
    """Stop lines against distance, and the times the ego crossed them against time, labelled with their ids."""
    at_s = blended_transform_factory(ax_s.transData, ax_s.transAxes)
    at_t = blended_transform_factory(ax_t.transData, ax_t.transAxes)
    marks = [(sig.id, sig.position_m, SIGNAL_LINE_COLOUR, "-", "signal") for sig in route.signals]
    marks += [(st.id, st.position_m, STOP_SIGN_COLOUR, "--", "stop-sign") for st in route.stop_signs]
    for ident, pos_m, colour, style, kind in marks:
        ax_s.axvline(pos_m, color=colour, ls=style, lw=1.2, alpha=0.85, zorder=1, gid=f"{kind}:{ident}")
        id_label(ax_s, pos_m, ident, colour, at_s)
        t_cross = crossing_time_s(df, pos_m)
        if t_cross is None:
            continue
        ax_t.axvline(
            t_cross, color=colour, ls=style, lw=1.0, alpha=0.8, zorder=1, gid=f"{kind}-crossing:{ident}"
        )
        ax_t.text(
            t_cross,
            0.935,
            ident,
            transform=at_t,
            ha="center",
            va="top",
            fontsize=8,
            color=colour,
            fontweight="bold",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": colour, "lw": 0.6},
            zorder=6,
        )


def _legend_handles(
    ax: Axes, route: Route | None, order: Sequence[str], colours: dict[str, str], has_states: bool
) -> list[Line2D | Patch]:
    handles: list[Line2D | Patch] = [h for h in ax.get_legend_handles_labels()[0] if isinstance(h, Line2D)]
    if route is not None and route.signals:
        handles.append(Line2D([], [], color=SIGNAL_LINE_COLOUR, lw=1.2, label="traffic light (stop line)"))
    if route is not None and route.stop_signs:
        handles.append(Line2D([], [], color=STOP_SIGN_COLOUR, ls="--", lw=1.2, label="STOP sign"))
    if has_states:
        handles += [
            Patch(
                fc=SIGNAL_STATE_COLOURS[k],
                ec="white",
                hatch=SIGNAL_BAND_HATCH,
                lw=0,
                label=f"next light: {name}",
            )
            for k, name in (("G", "green"), ("Y", "yellow"), ("R", "red"))
        ]
    handles += [Patch(color=colours[m], label=f"mode: {m}") for m in order if m]
    # band titles as legend entries without a symbol
    if has_states:
        i = next(k for k, h in enumerate(handles) if h.get_label() == "next light: green")
        handles.insert(i, Patch(visible=False, label="top band (against time):"))
    i = next((k for k, h in enumerate(handles) if h.get_label().startswith("mode: ")), len(handles))
    handles.insert(i, Patch(visible=False, label="bottom band, active mode:"))
    return handles


def plot_run(
    df: pd.DataFrame, route: Route | None = None, path: str | Path | None = None, *, title: str | None = None
) -> Figure:
    """Draw the figure of one run (see :func:`run_figure`); with ``path``, also save it as a PNG atomically."""
    fig = run_figure(df, route, title=title)
    if path is not None:
        save_png_atomically(fig, path)
    return fig


def run_title(summary: Mapping[str, Any]) -> str:
    """The title of a run's figure from its summary, e.g. ``v2i on arlington (kinematic, seed 42): fuel 325.5 g,
    travel time 487.2 s``."""
    title = f"{summary.get('case', 'run')} on {summary.get('scenario', '?')}"
    if "backend" in summary:
        title += f" ({summary['backend']}, seed {summary.get('seed', '?')})"
    facts = []
    if isinstance(summary.get("fuel_g"), int | float):
        facts.append(f"fuel {summary['fuel_g']:.1f} g")
    if isinstance(summary.get("travel_time_s"), int | float):
        facts.append(f"travel time {summary['travel_time_s']:.1f} s")
    return title + (": " + ", ".join(facts) if facts else "")
