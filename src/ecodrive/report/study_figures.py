"""Figures of the study (the paper's section 5), drawn with matplotlib's object API on the Agg canvas.

- :func:`plot_v2i_comparison` is the paper's Figure 11: the speed of case 1 (Eco-Cruise only, stopping at every
  signal) and case 2 (Eco-Cruise with Eco-Stop and Pass-at-Green) against distance, with the speed limit, the
  signals (and their state when each run crossed them), the STOP sign and each run's cumulative fuel.
- :func:`plot_car_following` is Figures 12-14 (cases 3-5, with traffic): ego and lead speed, the gap and the active
  mode against time, with any safety override marked.
- :func:`plot_time_space` is a time-space diagram of any runs over the signals' red/yellow/green phases.

Every function takes trace DataFrames with the columns of :data:`ecodrive.report.trace.TRACE_COLUMNS`, saves a
PNG atomically and leaves nothing in pyplot's global state. This module draws Figures 12-14 and gathers the rest:
Figure 11 is drawn in :mod:`ecodrive.report.v2i_figure`, the time-space diagram in
:mod:`ecodrive.report.time_space`, and what they share (colours, trace measurements) is
:mod:`ecodrive.report.figure_kit`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory

from ecodrive.report.figure_kit import (
    CAR_FOLLOWING_MODES,
    CASE_COLOURS,
    CROSSING_LINE_COLOUR,
    EGO_COLOUR,
    EXTRA_MODE_COLOURS,
    GAP_AXIS_CAP_M,
    LEAD_COLOUR,
    MODE_COLOURS,
    OVERRIDE_COLOUR,
    REQUIRED_FOLLOWING_COLUMNS,
    REQUIRED_SPEED_COLUMNS,
    RUN_COLOURS,
    SIGNAL_LINE_COLOUR,
    SIGNAL_STATE_COLOURS,
    SPEED_LIMIT_COLOUR,
    STOP_SIGN_COLOUR,
    WIDE_FIGURE_SIZE_IN,
    check_trace,
    crossing_time_s,
    id_label,
    mode_colours,
    mode_intervals,
    mode_order,
    mph,
    new_figure,
    signal_phases,
    speed_axes,
    step_length_s,
    stopped_time_before_s,
    trace_fuel_g,
    true_intervals,
)
from ecodrive.report.figures import save_png_atomically
from ecodrive.report.time_space import plot_time_space, time_space_figure
from ecodrive.report.v2i_figure import plot_v2i_comparison, v2i_comparison_figure
from ecodrive.route import Route

__all__ = [
    "CAR_FOLLOWING_MODES",
    "CASE_COLOURS",
    "CROSSING_LINE_COLOUR",
    "EGO_COLOUR",
    "EXTRA_MODE_COLOURS",
    "GAP_AXIS_CAP_M",
    "LEAD_COLOUR",
    "MODE_COLOURS",
    "OVERRIDE_COLOUR",
    "REQUIRED_FOLLOWING_COLUMNS",
    "REQUIRED_SPEED_COLUMNS",
    "RUN_COLOURS",
    "SIGNAL_LINE_COLOUR",
    "SIGNAL_STATE_COLOURS",
    "SPEED_LIMIT_COLOUR",
    "STOP_SIGN_COLOUR",
    "WIDE_FIGURE_SIZE_IN",
    "car_following_figure",
    "crossing_time_s",
    "mode_intervals",
    "plot_car_following",
    "plot_time_space",
    "plot_v2i_comparison",
    "signal_phases",
    "step_length_s",
    "stopped_time_before_s",
    "time_space_figure",
    "trace_fuel_g",
    "v2i_comparison_figure",
]


def car_following_figure(
    df: pd.DataFrame,
    title: str,
    *,
    route: Route | None = None,
    follow_gap_m: float | None = None,
) -> Figure:
    """Figures 12-14 as a matplotlib Figure (not attached to pyplot), all panels against time.

    Top: ego speed, its reference, the lead's speed (while there is a lead) and the speed limit, in mph (m/s on the
    right); safety overrides as red crosses. Middle: the gap to the lead, the car-following threshold
    ``follow_gap_m`` (default: the controller's ``follow_enter_gap_m``, 50 m, the paper's section 4) and the
    times a car-following mode is active (shaded). Bottom: the active mode, one row per mode (plus a row for
    safety overrides). With ``route``, the times the ego crosses each stop line are marked in every panel.
    """
    check_trace(df, REQUIRED_FOLLOWING_COLUMNS, "car-following trace")
    if follow_gap_m is None:
        from ecodrive.control.controller import ControllerConfig

        follow_gap_m = ControllerConfig().follow_enter_gap_m
    t = df["t_s"].to_numpy(float)
    dt = step_length_s(df)
    v = df["v_mps"].to_numpy(float)
    lead_ids = df["lead_id"].fillna("").astype(str).to_numpy()
    has_lead = lead_ids != ""
    # a new lead starts a new line: no vertical jump joins two different vehicles
    new_lead = np.concatenate([[False], lead_ids[1:] != lead_ids[:-1]])
    shown = has_lead & ~new_lead
    gap = np.where(shown, df["gap_m"].to_numpy(float), np.nan)
    lead_v = np.where(shown, df["lead_speed_mps"].to_numpy(float), np.nan)
    override = df["safety_override"].fillna(False).to_numpy(bool)
    modes = df["mode"].fillna("").astype(str)
    intervals = mode_intervals(df.assign(mode=modes))
    order = mode_order(modes)
    colours = mode_colours(order)
    rows = [*order, "safety override"] if override.any() else order

    fig = new_figure((WIDE_FIGURE_SIZE_IN[0], 8.4))
    mode_height = 0.45 + 0.28 * len(rows)
    ax_v, ax_g, ax_m = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [3.0, 1.9, mode_height]})

    # speed panel
    ax_v.plot(
        t,
        mph(df["speed_limit_mps"].to_numpy(float)),
        color=SPEED_LIMIT_COLOUR,
        lw=1.1,
        drawstyle="steps-post",
        label="speed limit",
    )
    ax_v.plot(t, mph(df["v_ref_mps"].to_numpy(float)), color="0.45", lw=1.0, ls=":", label="ego reference")
    if has_lead.any():
        ax_v.plot(t, mph(lead_v), color=LEAD_COLOUR, lw=1.3, alpha=0.9, label="lead speed")
    ax_v.plot(t, mph(v), color=EGO_COLOUR, lw=1.9, label="ego speed")
    if override.any():
        ax_v.plot(
            t[override],
            mph(v[override]),
            ls="none",
            marker="x",
            ms=6,
            mew=1.6,
            color=OVERRIDE_COLOUR,
            label=f"safety override ({int(override.sum())} steps)",
        )
    finite_v = [x for x in (v, lead_v, df["speed_limit_mps"].to_numpy(float)) if np.any(np.isfinite(x))]
    top = max(float(np.nanmax(mph(x))) for x in finite_v)
    ax_v.set_ylim(0.0, 1.15 * top)
    speed_axes(ax_v)
    ax_v.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=5, fontsize=9, frameon=False)

    # gap panel
    following = modes.isin(sorted(CAR_FOLLOWING_MODES)).to_numpy()
    follow_colour = next((colours[m] for m in order if m in CAR_FOLLOWING_MODES), "0.6")
    for a, b in true_intervals(t, following, dt):
        ax_g.axvspan(a, b, color=follow_colour, alpha=0.15, lw=0)
    if has_lead.any():
        ax_g.plot(t, gap, color=LEAD_COLOUR, lw=1.5, label="gap to lead")
        gap_top = min(1.08 * float(np.nanmax(gap)), GAP_AXIS_CAP_M)
    else:
        ax_g.text(0.5, 0.5, "no lead vehicle in this run", transform=ax_g.transAxes, ha="center", va="center")
        gap_top = 2.0 * follow_gap_m
    ax_g.axhline(follow_gap_m, color="0.3", ls="--", lw=1.0)
    ax_g.text(
        0.002,
        follow_gap_m,
        f" car following below {follow_gap_m:g} m",
        transform=ax_g.get_yaxis_transform(),
        ha="left",
        va="bottom",
        fontsize=8,
        color="0.3",
    )
    ax_g.set_ylim(0.0, max(gap_top, 1.2 * follow_gap_m))
    ax_g.set_ylabel("gap [m]")
    ax_g.grid(True, color="0.9", lw=0.6)
    if following.any():
        ax_g.legend(
            handles=[
                Line2D([], [], color=LEAD_COLOUR, lw=1.5, label="gap to lead"),
                Patch(color=follow_colour, alpha=0.3, label="car-following mode active"),
            ],
            loc="upper right",
            fontsize=8,
            framealpha=0.9,
        )

    # mode panel: one row per mode, bars where it is active
    y_of = {m: len(rows) - 1 - i for i, m in enumerate(rows)}
    for a, b, m in intervals:
        ax_m.broken_barh([(a, b - a)], (y_of[m] - 0.38, 0.76), color=colours[m], lw=0)
    if override.any():
        spans = true_intervals(t, override, dt)
        ax_m.broken_barh(
            [(a, max(b - a, 1.0)) for a, b in spans],
            (y_of["safety override"] - 0.38, 0.76),
            color=OVERRIDE_COLOUR,
        )
    time_in = {m: sum(b - a for a, b, mm in intervals if mm == m) for m in order}
    tick_labels = [
        f"{m} ({time_in[m]:.0f} s)" if m in time_in else f"{m} ({int(override.sum())} steps)" for m in rows
    ]
    ax_m.set_yticks([y_of[m] for m in rows], tick_labels, fontsize=8.5)
    ax_m.set_ylim(-0.6, len(rows) - 0.4)
    ax_m.set_xlabel("time [s]")
    ax_m.set_ylabel("active mode")
    ax_m.grid(True, axis="x", color="0.9", lw=0.6)
    ax_m.set_xlim(float(t[0]), float(t[-1] + dt))

    if route is not None:
        _mark_crossings(route, df, (ax_v, ax_g, ax_m))
    fig.suptitle(title)
    return fig


def _mark_crossings(route: Route, df: pd.DataFrame, axes: Sequence[Axes]) -> None:
    at = blended_transform_factory(axes[0].transData, axes[0].transAxes)
    marks = [(sig.id, sig.position_m, SIGNAL_LINE_COLOUR) for sig in route.signals]
    marks += [(st.id, st.position_m, STOP_SIGN_COLOUR) for st in route.stop_signs]
    for ident, pos_m, colour in marks:
        t_cross = crossing_time_s(df, pos_m)
        if t_cross is None:
            continue
        for ax in axes:
            ax.axvline(t_cross, color=colour, lw=0.9, ls=":", alpha=0.9, zorder=0.5)
        id_label(axes[0], t_cross, ident, colour, at)


def plot_car_following(
    df: pd.DataFrame,
    path: str | Path,
    title: str,
    *,
    route: Route | None = None,
    follow_gap_m: float | None = None,
) -> Path:
    """Draw a car-following figure (Figures 12-14, see :func:`car_following_figure`); save it as a PNG."""
    return save_png_atomically(car_following_figure(df, title, route=route, follow_gap_m=follow_gap_m), path)
