"""``distributions.png`` of a sweep: per-case fuel distributions and the paired fuel reductions.

Left: the fuel [g] of every successful run, one box per case (and per swept level), with the runs as points.
Right: the per-seed fuel reductions [%] of each case against its reference (see :mod:`ecodrive.report.stats`),
with a line at zero. Drawn with matplotlib's object API on the Agg canvas (no pyplot, no global state) and saved
atomically.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ecodrive.atomic import atomic_open
from ecodrive.report.stats import (
    DEFAULT_REFERENCE,
    EXTRA_PAIRS,
    ordered_cases,
    paired_reductions,
    read_runs,
    swept_levels,
)

FIGURE_SIZE_IN = (12.0, 5.5)
"""Size of the figure [in]: two panels side by side."""
FIGURE_DPI = 130
"""Resolution of the saved PNG [dots per inch]."""
JITTER = 0.12
"""Half-width of the horizontal jitter of the points, in box widths [-]."""
MAX_BOXES = 40
"""Beyond this many groups a panel shows only the first ones (a note says so) [-]."""
LEVEL_LABELS: dict[str, str] = {
    "demand_veh_per_hour": "{:g} veh/h",
    "erratic_share": "erratic {:g}",
    "offset_shift_s": "shift {:g} s",
}
"""How a level appears under a box."""


def _label(first: str, levels: dict[str, float]) -> str:
    parts = [LEVEL_LABELS[c].format(v) for c, v in levels.items() if pd.notna(v)]
    return "\n".join([first, *parts])


def _boxes(ax: Axes, groups: Sequence[tuple[str, np.ndarray]], ylabel: str, empty_text: str) -> None:
    shown = [(label, vals[np.isfinite(vals)]) for label, vals in groups[:MAX_BOXES]]
    shown = [(label, vals) for label, vals in shown if vals.size]
    if not shown:
        ax.text(0.5, 0.5, empty_text, ha="center", va="center", transform=ax.transAxes)
        ax.set_xticks([])
        return
    data = [vals for _, vals in shown]
    positions = np.arange(1, len(shown) + 1)
    ax.boxplot(data, positions=positions, widths=0.5, showfliers=False)
    rng = np.random.default_rng(0)
    for pos, vals in zip(positions, data, strict=True):
        ax.plot(pos + rng.uniform(-JITTER, JITTER, vals.size), vals, "o", ms=3.5, alpha=0.6, color="tab:blue")
    ax.set_xticks(positions, [label for label, _ in shown], fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    if len(groups) > MAX_BOXES:
        ax.set_title(f"(first {MAX_BOXES} of {len(groups)} groups)", fontsize=8, loc="right")


def plot_distributions(
    runs_csv: str | Path,
    path: str | Path,
    reference: str | None = DEFAULT_REFERENCE,
    extra_pairs: Iterable[tuple[str, str]] = EXTRA_PAIRS,
    title: str | None = None,
) -> Path:
    """Draw ``distributions.png`` (at ``path``) from a sweep's ``runs.csv``."""
    runs = read_runs(runs_csv)
    ok = runs[runs["status"] == "ok"] if not runs.empty else runs
    levels = swept_levels(ok) if not ok.empty else []
    fuel_groups: list[tuple[str, np.ndarray]] = []
    if not ok.empty:
        case_order = ordered_cases(ok["case"])
        for case in case_order:
            sub = ok[ok["case"] == case]
            if levels:
                for lv, grp in sub.groupby(levels, dropna=False, sort=True):
                    lv_t = lv if isinstance(lv, tuple) else (lv,)
                    values = pd.to_numeric(grp["fuel_g"], errors="coerce").to_numpy(float)
                    fuel_groups.append((_label(case, dict(zip(levels, lv_t, strict=True))), values))
            else:
                fuel_groups.append((case, pd.to_numeric(sub["fuel_g"], errors="coerce").to_numpy(float)))
    red = paired_reductions(runs, reference, extra_pairs) if not runs.empty else pd.DataFrame()
    red_groups: list[tuple[str, np.ndarray]] = []
    if not red.empty:
        red = red[red["quantity"] == "fuel_reduction_pct"]
        for (case, ref, *lv), grp in red.groupby(["case", "reference", *levels], dropna=False, sort=False):
            label = _label(f"{case}\nvs {ref}", dict(zip(levels, lv, strict=True)))
            red_groups.append((label, grp["value"].to_numpy(float)))

    fig = Figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax_fuel, ax_red = fig.subplots(1, 2, width_ratios=[1.2, 1.0])
    _boxes(ax_fuel, fuel_groups, "fuel per run [g]", "no successful runs")
    ax_fuel.set_title("Fuel per case", loc="left")
    _boxes(ax_red, red_groups, "fuel reduction, paired by seed [%]", "no paired runs")
    ax_red.set_title("Paired fuel reductions", loc="left")
    if red_groups:
        ax_red.axhline(0.0, color="0.3", lw=0.8)
    if title:
        fig.suptitle(title)
    target = Path(path)
    with atomic_open(target, "wb") as fh:
        fig.savefig(fh, format="png")
    return target
