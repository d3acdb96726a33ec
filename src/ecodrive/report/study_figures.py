"""Figures of the study (the paper's section 5), drawn with matplotlib's object API on the Agg canvas.

- :func:`plot_v2i_comparison` is the paper's Figure 11: the speed of case 1 (Eco-Cruise only, stopping at every
  signal) and case 2 (Eco-Cruise with Eco-Stop and Pass-at-Green) against distance, with the speed limit, the
  signals (and their state when each run crossed them), the STOP sign and each run's cumulative fuel.
- :func:`plot_car_following` is Figures 12-14 (cases 3-5, with traffic): ego and lead speed, the gap and the active
  mode against time, with any safety override marked.
- :func:`plot_time_space` is a time-space diagram of any runs over the signals' red/yellow/green phases.

Every function takes trace DataFrames with the columns of :data:`ecodrive.report.trace.TRACE_COLUMNS`, saves a
PNG atomically and leaves nothing in pyplot's global state.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory

from ecodrive.report.figures import save_png_atomically
from ecodrive.route import Route, Signal
from ecodrive.units import MPH_TO_MPS

WIDE_FIGURE_SIZE_IN = (12.0, 7.6)
"""Size of the study figures [in]: wide enough to read a 7 km, 10 min trip at 150 dpi."""
SIGNAL_STATE_COLOURS: dict[str, str] = {"G": "#2ca02c", "Y": "#f2b701", "R": "#d62728"}
"""Traffic-light phase colours (green, amber, red)."""
SIGNAL_LINE_COLOUR = "tab:green"
"""Traffic-light stop lines (as in Figure 8)."""
STOP_SIGN_COLOUR = "#8b0000"
"""STOP-sign lines: dark red, distinct from a red phase."""
SPEED_LIMIT_COLOUR = "0.15"
"""Speed-limit step line: near-black (as in Figure 8)."""
CASE_COLOURS: tuple[str, str] = ("#3a86d4", "#e0605a")
"""Figure 11's two runs: light blue for case 1, light red for case 2, as in the paper."""
RUN_COLOURS: tuple[str, ...] = (
    "#1f77b4",
    "#ff7f0e",
    "#9467bd",
    "#17becf",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#000000",
)
"""Colours of the runs of a time-space diagram, in order (none is a signal-phase colour)."""
EGO_COLOUR = "#1f77b4"
"""Ego speed in the car-following figures."""
LEAD_COLOUR = "#ff7f0e"
"""Lead speed and gap in the car-following figures."""
OVERRIDE_COLOUR = "#d62728"
"""Safety-override markers."""
MODE_COLOURS: dict[str, str] = {
    "eco-cruise": "#1f77b4",
    "pass-at-green": "#2ca02c",
    "eco-approach": "#bcbd22",
    "eco-departure": "#17becf",
    "eco-stop": "#d62728",
    "stop-wait": "#8c564b",
    "speed-up": "#9467bd",
    "speed-down": "#c5b0d5",
    "acc": "#ff7f0e",
    "cacc": "#a6761d",
    "eco-cacc": "#e7298a",
    "lane-change": "#000000",
    "lane_change": "#000000",
    "sumo-driver": "#aec7e8",
}
"""Colour of each known mode (the names of the trace's ``mode`` column); others get :data:`EXTRA_MODE_COLOURS`."""
EXTRA_MODE_COLOURS: tuple[str, ...] = ("#98df8a", "#ff9896", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5")
"""Colours for mode names not in :data:`MODE_COLOURS`, in order of first appearance."""
CAR_FOLLOWING_MODES: frozenset[str] = frozenset({"acc", "cacc", "eco-cacc"})
"""Modes that follow a lead (shaded in the gap panel)."""
GAP_AXIS_CAP_M = 200.0
"""The gap panel shows at most this range, so far-away leads do not squash the close-following part [m]."""
CROSSING_LINE_COLOUR = "0.55"
"""Vertical marks at the times the ego crosses a stop line (car-following figures)."""

REQUIRED_SPEED_COLUMNS: tuple[str, ...] = ("t_s", "s_m", "v_mps", "fuel_rate_g_s")
"""Trace columns every study figure needs."""
REQUIRED_FOLLOWING_COLUMNS: tuple[str, ...] = (
    "t_s",
    "s_m",
    "v_mps",
    "v_ref_mps",
    "speed_limit_mps",
    "mode",
    "lead_id",
    "gap_m",
    "lead_speed_mps",
    "safety_override",
)
"""Trace columns the car-following figure needs."""


def _mph(v_mps: np.ndarray | float) -> np.ndarray:
    return np.asarray(v_mps, dtype=float) / MPH_TO_MPS


def _mps(v_mph: np.ndarray | float) -> np.ndarray:
    return np.asarray(v_mph, dtype=float) * MPH_TO_MPS


def _new_figure(size_in: tuple[float, float] = WIDE_FIGURE_SIZE_IN) -> Figure:
    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _check_trace(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    """Raise ``ValueError`` naming ``what`` if ``df`` is empty, lacks a column or has non-finite t/s/v."""
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{what}: expected a pandas DataFrame, got {type(df).__name__}")
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{what}: trace lacks column(s) {', '.join(missing)}")
    if len(df) < 2:
        raise ValueError(f"{what}: trace needs at least 2 rows, got {len(df)}")
    for col in ("t_s", "s_m", "v_mps"):
        if not np.all(np.isfinite(df[col].to_numpy(float))):
            raise ValueError(f"{what}: column {col} must be finite")


def step_length_s(df: pd.DataFrame) -> float:
    """The trace's control step: the median time between rows [s]."""
    return float(np.median(np.diff(df["t_s"].to_numpy(float))))


def trace_fuel_g(df: pd.DataFrame) -> float:
    """Fuel of a run from its trace: the sum of ``fuel_rate_g_s`` times the step (as the run's summary) [g]."""
    return float(np.nansum(df["fuel_rate_g_s"].to_numpy(float)) * step_length_s(df))


def crossing_time_s(df: pd.DataFrame, position_m: float) -> float | None:
    """Time at which the run's front first reaches ``position_m`` (interpolated within the step), or ``None``."""
    s = df["s_m"].to_numpy(float)
    t = df["t_s"].to_numpy(float)
    idx = np.nonzero((s[:-1] < position_m) & (s[1:] >= position_m))[0]
    if len(idx) == 0:
        return None
    i = int(idx[0])
    frac = (position_m - s[i]) / max(s[i + 1] - s[i], 1e-12)
    return float(t[i] + frac * (t[i + 1] - t[i]))


def stopped_time_before_s(
    df: pd.DataFrame, position_m: float, zone_m: float = 30.0, stop_speed_mps: float = 0.1
) -> float:
    """Time the run spent stopped within ``zone_m`` before a stop line [s] (its wait at that intersection)."""
    s = df["s_m"].to_numpy(float)
    v = df["v_mps"].to_numpy(float)
    near = (s >= position_m - zone_m) & (s <= position_m) & (v < stop_speed_mps)
    return float(np.count_nonzero(near) * step_length_s(df))


def signal_phases(signal: Signal, t0_s: float, t1_s: float) -> list[tuple[float, float, str]]:
    """The signal's phases overlapping [t0, t1] as (start, end, state) with state in G/Y/R, clipped to [t0, t1]."""
    out: list[tuple[float, float, str]] = []
    if not t1_s > t0_s:
        return out
    k = math.floor((t0_s - signal.offset_s) / signal.cycle_s)
    while True:
        g_start = signal.offset_s + k * signal.cycle_s
        if g_start >= t1_s:
            break
        g_end = g_start + signal.green_s
        y_end = g_end + signal.yellow_s
        for a, b, state in (
            (g_start, g_end, "G"),
            (g_end, y_end, "Y"),
            (y_end, g_start + signal.cycle_s, "R"),
        ):
            lo, hi = max(a, t0_s), min(b, t1_s)
            if hi > lo:
                out.append((lo, hi, state))
        k += 1
    return out


def _mode_colours(modes: Sequence[str]) -> dict[str, str]:
    colours: dict[str, str] = {}
    extra = 0
    for m in modes:
        if m in MODE_COLOURS:
            colours[m] = MODE_COLOURS[m]
        else:
            colours[m] = EXTRA_MODE_COLOURS[extra % len(EXTRA_MODE_COLOURS)]
            extra += 1
    return colours


def _mode_order(modes: Iterable[str]) -> list[str]:
    """Modes in a fixed reading order: the road modes first, then car following, then anything else."""
    known = list(MODE_COLOURS)
    present = list(dict.fromkeys(modes))
    return sorted(present, key=lambda m: (known.index(m) if m in known else len(known), present.index(m)))


def mode_intervals(df: pd.DataFrame) -> list[tuple[float, float, str]]:
    """Consecutive rows with the same mode as (start, end, mode); each row lasts until the next one [s]."""
    t = df["t_s"].to_numpy(float)
    modes = df["mode"].astype(str).to_numpy()
    ends = np.append(t[1:], t[-1] + step_length_s(df))
    change = np.nonzero(modes[1:] != modes[:-1])[0] + 1
    starts_idx = np.concatenate([[0], change])
    ends_idx = np.concatenate([change, [len(t)]]) - 1
    return [(float(t[i]), float(ends[j]), str(modes[i])) for i, j in zip(starts_idx, ends_idx, strict=True)]


def _true_intervals(t_s: np.ndarray, flag: np.ndarray, dt_s: float) -> list[tuple[float, float]]:
    ends = np.append(t_s[1:], t_s[-1] + dt_s)
    out = []
    i = 0
    n = len(flag)
    while i < n:
        if flag[i]:
            j = i
            while j + 1 < n and flag[j + 1]:
                j += 1
            out.append((float(t_s[i]), float(ends[j])))
            i = j + 1
        else:
            i += 1
    return out


def _speed_axes(ax: Axes, label: str = "speed [mph]") -> None:
    ax.set_ylabel(label)
    ax.secondary_yaxis("right", functions=(_mps, _mph)).set_ylabel("speed [m/s]")
    ax.grid(True, color="0.9", lw=0.6)


# --------------------------------------------------------------------------------------------- Figure 11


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
        _check_trace(df, REQUIRED_SPEED_COLUMNS, what)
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

    fig = _new_figure()
    ax_v, ax_f = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3.2, 1.2]})

    bounds_m = np.concatenate([route.segment_start_m[:1], route.segment_end_m])
    limits_mph = _mph(np.append(route.segment_speed_limit_mps, route.segment_speed_limit_mps[-1]))
    ax_v.step(bounds_m, limits_mph, where="post", color=SPEED_LIMIT_COLOUR, lw=1.3, label="speed limit")
    v_max_mph = float(limits_mph.max())
    for df, name, fuel, colour in zip(runs, names, fuels, CASE_COLOURS, strict=True):
        s = df["s_m"].to_numpy(float)
        v_mph = _mph(df["v_mps"].to_numpy(float))
        v_max_mph = max(v_max_mph, float(v_mph.max()))
        label = name if fuel is None else f"{name}: {fuel:.1f} g"
        ax_v.plot(s, v_mph, color=colour, lw=1.9, label=label)
        cum_fuel = np.cumsum(np.nan_to_num(df["fuel_rate_g_s"].to_numpy(float))) * step_length_s(df)
        ax_f.plot(s, cum_fuel, color=colour, lw=1.7)
    top_mph = 1.42 * v_max_mph  # room above the speeds for the signal labels and crossing boxes
    ax_v.set_ylim(0.0, top_mph)
    _speed_axes(ax_v)

    at = blended_transform_factory(ax_v.transData, ax_v.transAxes)
    for sig in route.signals:
        for ax in (ax_v, ax_f):
            ax.axvline(sig.position_m, color=SIGNAL_LINE_COLOUR, lw=1.2, alpha=0.8, zorder=1)
        _id_label(ax_v, sig.position_m, sig.id, SIGNAL_LINE_COLOUR, at)
        for k, (df, colour) in enumerate(zip(runs, CASE_COLOURS, strict=True)):
            t_cross = crossing_time_s(df, sig.position_m)
            if t_cross is None:
                continue
            state = sig.state_at(t_cross)
            wait_s = stopped_time_before_s(df, sig.position_m)
            text = f"{state} {t_cross:.0f} s" + (f"\nwait {_seconds(wait_s)}" if wait_s > 0.0 else "")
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
        _id_label(ax_v, st.position_m, st.id, STOP_SIGN_COLOUR, at)
        for k, (df, colour) in enumerate(zip(runs, CASE_COLOURS, strict=True)):
            t_cross = crossing_time_s(df, st.position_m)
            if t_cross is None:
                continue
            wait_s = stopped_time_before_s(df, st.position_m)
            text = f"{t_cross:.0f} s\n" + (f"stop {_seconds(wait_s)}" if wait_s > 0.0 else "no stop")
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


def _seconds(duration_s: float) -> str:
    """A short duration for a label: one decimal below 10 s (a brief full stop still shows), whole seconds above."""
    return f"{duration_s:.1f} s" if duration_s < 9.95 else f"{duration_s:.0f} s"


def _id_label(ax: Axes, x: float, text: str, colour: str, transform: object) -> None:
    ax.text(
        x,
        0.985,
        text,
        transform=transform,
        ha="center",
        va="top",
        fontsize=9,
        color=colour,
        fontweight="bold",
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": colour, "lw": 0.8},
        zorder=6,
    )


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


# ----------------------------------------------------------------------------------------- Figures 12-14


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
    _check_trace(df, REQUIRED_FOLLOWING_COLUMNS, "car-following trace")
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
    order = _mode_order(modes)
    colours = _mode_colours(order)
    rows = [*order, "safety override"] if override.any() else order

    fig = _new_figure((WIDE_FIGURE_SIZE_IN[0], 8.4))
    mode_height = 0.45 + 0.28 * len(rows)
    ax_v, ax_g, ax_m = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [3.0, 1.9, mode_height]})

    # speed panel
    ax_v.plot(
        t,
        _mph(df["speed_limit_mps"].to_numpy(float)),
        color=SPEED_LIMIT_COLOUR,
        lw=1.1,
        drawstyle="steps-post",
        label="speed limit",
    )
    ax_v.plot(t, _mph(df["v_ref_mps"].to_numpy(float)), color="0.45", lw=1.0, ls=":", label="ego reference")
    if has_lead.any():
        ax_v.plot(t, _mph(lead_v), color=LEAD_COLOUR, lw=1.3, alpha=0.9, label="lead speed")
    ax_v.plot(t, _mph(v), color=EGO_COLOUR, lw=1.9, label="ego speed")
    if override.any():
        ax_v.plot(
            t[override],
            _mph(v[override]),
            ls="none",
            marker="x",
            ms=6,
            mew=1.6,
            color=OVERRIDE_COLOUR,
            label=f"safety override ({int(override.sum())} steps)",
        )
    finite_v = [x for x in (v, lead_v, df["speed_limit_mps"].to_numpy(float)) if np.any(np.isfinite(x))]
    top = max(float(np.nanmax(_mph(x))) for x in finite_v)
    ax_v.set_ylim(0.0, 1.15 * top)
    _speed_axes(ax_v)
    ax_v.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=5, fontsize=9, frameon=False)

    # gap panel
    following = modes.isin(sorted(CAR_FOLLOWING_MODES)).to_numpy()
    follow_colour = next((colours[m] for m in order if m in CAR_FOLLOWING_MODES), "0.6")
    for a, b in _true_intervals(t, following, dt):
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
        spans = _true_intervals(t, override, dt)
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
        _id_label(axes[0], t_cross, ident, colour, at)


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


# ---------------------------------------------------------------------------------------- time-space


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
        _check_trace(df, ("t_s", "s_m"), f"run {name!r}")
    t_lo = min(float(df["t_s"].min()) for df in runs.values())
    t_hi = max(float(df["t_s"].max()) for df in runs.values())
    if t_window is not None:
        t0, t1 = float(t_window[0]), float(t_window[1])
        if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
            raise ValueError(f"t_window: need finite (start, end) with end > start, got {t_window!r}")
    else:
        pad = 0.01 * (t_hi - t_lo)
        t0, t1 = t_lo - pad, t_hi + pad

    fig = _new_figure((WIDE_FIGURE_SIZE_IN[0], 8.0))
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
