"""What the study figures share: their colours, the checks of a trace DataFrame, what they measure in a trace
(the step, the fuel, when a run crosses a stop line and how long it waited there, the intervals of each mode,
a signal's phases over time) and small axes helpers.

Traces are DataFrames with the columns of :data:`ecodrive.report.trace.TRACE_COLUMNS`. Figures are drawn with
matplotlib's object API on the Agg canvas (:func:`new_figure`): nothing goes through pyplot's global state.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ecodrive.route import Signal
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


def mph(v_mps: np.ndarray | float) -> np.ndarray:
    return np.asarray(v_mps, dtype=float) / MPH_TO_MPS


def mps(v_mph: np.ndarray | float) -> np.ndarray:
    return np.asarray(v_mph, dtype=float) * MPH_TO_MPS


def new_figure(size_in: tuple[float, float] = WIDE_FIGURE_SIZE_IN) -> Figure:
    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def check_trace(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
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


def mode_colours(modes: Sequence[str]) -> dict[str, str]:
    colours: dict[str, str] = {}
    extra = 0
    for m in modes:
        if m in MODE_COLOURS:
            colours[m] = MODE_COLOURS[m]
        else:
            colours[m] = EXTRA_MODE_COLOURS[extra % len(EXTRA_MODE_COLOURS)]
            extra += 1
    return colours


def mode_order(modes: Iterable[str]) -> list[str]:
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


def true_intervals(t_s: np.ndarray, flag: np.ndarray, dt_s: float) -> list[tuple[float, float]]:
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


def speed_axes(ax: Axes, label: str = "speed [mph]") -> None:
    ax.set_ylabel(label)
    ax.secondary_yaxis("right", functions=(mps, mph)).set_ylabel("speed [m/s]")
    ax.grid(True, color="0.9", lw=0.6)


def seconds_label(duration_s: float) -> str:
    """A short duration for a label: one decimal below 10 s (a brief full stop still shows), whole seconds above."""
    return f"{duration_s:.1f} s" if duration_s < 9.95 else f"{duration_s:.0f} s"


def id_label(ax: Axes, x: float, text: str, colour: str, transform: object) -> None:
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
