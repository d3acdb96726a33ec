"""The paper's Figure 11: the speed of case 1 (Eco-Cruise only, stopping at every signal) and case 2
(Eco-Cruise with Eco-Stop and Pass-at-Green) against distance, with the speed limit, the signals (and their state
when each run crossed them), the STOP signs and each run's cumulative fuel.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory

from ecodrive.report.figure_kit import (
    CASE_COLOURS,
    REQUIRED_SPEED_COLUMNS,
    SIGNAL_LINE_COLOUR,
    SIGNAL_STATE_COLOURS,
    SPEED_LIMIT_COLOUR,
    STOP_SIGN_COLOUR,
    check_trace,
    crossing_time_s,
    id_label,
    mph,
    new_figure,
    seconds_label,
    speed_axes,
    step_length_s,
    stopped_time_before_s,
    trace_fuel_g,
)
from ecodrive.report.figures import save_png_atomically
from ecodrive.route import Route


def v2i_comparison_figure(
    route: Route,
    eco_cruise_df: pd.DataFrame,
    v2i_df: pd.DataFrame,
    labels: Sequence[str] | None = None,
    *,
    fuel_g: Sequence[float | None] | None = None,
    title: str | None = None,
) -> Figure:
    """The paper's Figure 11 as a matplotlib Figure (not attached to pyplot).

    Top panel: speed of both runs against distance in mph (m/s on the right), the speed limit, the signals (solid
    green) and STOP signs (dashed dark red) labelled with their ids; under each signal's label, one box per run with
    the state (G/Y/R) and time at which that run crossed the line, and how long it waited there. Bottom panel: each
    run's cumulative fuel against distance. ``labels`` name the two runs; ``fuel_g`` (default: from the traces)
    is shown in the legend.
    """
    runs = [eco_cruise_df, v2i_df]
    for df, what in zip(runs, ("eco_cruise_df", "v2i_df"), strict=True):
        check_trace(df, REQUIRED_SPEED_COLUMNS, what)
    names = (
        list(labels)
        if labels is not None
        else ["Case 1: Eco-Cruise only", "Case 2: Eco-Cruise + Eco-Stop + PaG"]
    )
    if len(names) != 2:
        raise ValueError(f"labels: need 2 names (case 1, case 2), got {len(names)}")
    fuels = list(fuel_g) if fuel_g is not None else [trace_fuel_g(df) for df in runs]
    if len(fuels) != 2:
        raise ValueError(f"fuel_g: need 2 values (case 1, case 2), got {len(fuels)}")

    fig = new_figure()
    ax_v, ax_f = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3.2, 1.2]})

    bounds_m = np.concatenate([route.segment_start_m[:1], route.segment_end_m])
    limits_mph = mph(np.append(route.segment_speed_limit_mps, route.segment_speed_limit_mps[-1]))
    ax_v.step(bounds_m, limits_mph, where="post", color=SPEED_LIMIT_COLOUR, lw=1.3, label="speed limit")
    v_max_mph = float(limits_mph.max())
    for df, name, fuel, colour in zip(runs, names, fuels, CASE_COLOURS, strict=True):
        s = df["s_m"].to_numpy(float)
        v_mph = mph(df["v_mps"].to_numpy(float))
        v_max_mph = max(v_max_mph, float(v_mph.max()))
        label = name if fuel is None else f"{name}: {fuel:.1f} g"
        ax_v.plot(s, v_mph, color=colour, lw=1.9, label=label)
        cum_fuel = np.cumsum(np.nan_to_num(df["fuel_rate_g_s"].to_numpy(float))) * step_length_s(df)
        ax_f.plot(s, cum_fuel, color=colour, lw=1.7)
    top_mph = 1.42 * v_max_mph  # room above the speeds for the signal labels and crossing boxes
    ax_v.set_ylim(0.0, top_mph)
    speed_axes(ax_v)

    at = blended_transform_factory(ax_v.transData, ax_v.transAxes)
    for sig in route.signals:
        for ax in (ax_v, ax_f):
            ax.axvline(sig.position_m, color=SIGNAL_LINE_COLOUR, lw=1.2, alpha=0.8, zorder=1)
        id_label(ax_v, sig.position_m, sig.id, SIGNAL_LINE_COLOUR, at)
        for k, (df, colour) in enumerate(zip(runs, CASE_COLOURS, strict=True)):
            t_cross = crossing_time_s(df, sig.position_m)
            if t_cross is None:
                continue
            state = sig.state_at(t_cross)
            wait_s = stopped_time_before_s(df, sig.position_m)
            text = f"{state} {t_cross:.0f} s" + (f"\nwait {seconds_label(wait_s)}" if wait_s > 0.0 else "")
            ax_v.text(
                sig.position_m,
                0.905 - 0.105 * k,
                text,
                transform=at,
                ha="center",
                va="top",
                fontsize=7.5,
                color="black" if state == "Y" else "white",
                fontweight="bold",
                linespacing=1.0,
                bbox={
                    "boxstyle": "round,pad=0.25",
                    "fc": SIGNAL_STATE_COLOURS[state],
                    "ec": colour,
                    "lw": 2.0,
                },
                zorder=5,
            )
    for st in route.stop_signs:
        for ax in (ax_v, ax_f):
            ax.axvline(st.position_m, color=STOP_SIGN_COLOUR, ls="--", lw=1.2, alpha=0.85, zorder=1)
        id_label(ax_v, st.position_m, st.id, STOP_SIGN_COLOUR, at)
        for k, (df, colour) in enumerate(zip(runs, CASE_COLOURS, strict=True)):
            t_cross = crossing_time_s(df, st.position_m)
            if t_cross is None:
                continue
            wait_s = stopped_time_before_s(df, st.position_m)
            text = f"{t_cross:.0f} s\n" + (f"stop {seconds_label(wait_s)}" if wait_s > 0.0 else "no stop")
            ax_v.text(
                st.position_m,
                0.905 - 0.105 * k,
                text,
                transform=at,
                ha="center",
                va="top",
                fontsize=7.5,
                color=STOP_SIGN_COLOUR,
                fontweight="bold",
                linespacing=1.0,
                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": colour, "lw": 2.0},
                zorder=5,
            )

    handles, _ = ax_v.get_legend_handles_labels()
    if route.signals:
        handles.append(Line2D([], [], color=SIGNAL_LINE_COLOUR, lw=1.2, label="traffic light"))
        handles.append(
            Patch(fc="white", ec="0.3", label="boxes: state, time and wait at each line (edge = run)")
        )
    if route.stop_signs:
        handles.append(Line2D([], [], color=STOP_SIGN_COLOUR, ls="--", lw=1.2, label="STOP sign"))
    ax_v.legend(
        handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=3, fontsize=9, frameon=False
    )

    ax_f.set_ylabel("cumulative fuel [g]")
    ax_f.set_xlabel("distance along the route [m]")
    ax_f.set_xlim(0.0, max(route.length_m, *(float(df["s_m"].max()) for df in runs)))
    ax_f.set_ylim(bottom=0.0)
    ax_f.grid(True, color="0.9", lw=0.6)
    fig.suptitle(title or f"Figure 11: ego speed without traffic, Eco-Cruise only vs V2I ({route.name})")
    return fig


def plot_v2i_comparison(
    route: Route,
    eco_cruise_df: pd.DataFrame,
    v2i_df: pd.DataFrame,
    path: str | Path,
    labels: Sequence[str] | None = None,
    *,
    fuel_g: Sequence[float | None] | None = None,
    title: str | None = None,
) -> Path:
    """Draw Figure 11 (case 1 vs case 2 speed against distance, see :func:`v2i_comparison_figure`); save a PNG."""
    return save_png_atomically(
        v2i_comparison_figure(route, eco_cruise_df, v2i_df, labels, fuel_g=fuel_g, title=title), path
    )
