"""The fault matrix's and the soak's files: ``OUT/NAME.csv`` (one row per run) and ``OUT/NAME.md`` (the totals,
then a table per grouping), with the totals and the one-line outcome their commands print."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ecodrive.atomic import write_text

ROW_COLUMNS: tuple[str, ...] = (
    "case",
    "condition",
    "seed",
    "demand_veh_per_hour",
    "erratic_share",
    "backend",
    "status",
    "error",
    "wall_time_s",
    "fuel_g",
    "travel_time_s",
    "stops",
    "collisions",
    "red_light_violations",
    "stop_sign_violations",
    "min_gap_m",
    "min_ttc_s",
    "min_accel_mps2",
    "max_accel_mps2",
    "max_abs_jerk_mps3",
    "p95_abs_jerk_mps3",
    "share_abs_accel_over_2_mps2",
    "spat_untrusted_time_s",
    "v2v_messages_sent",
    "v2v_messages_lost",
    "lane_changes",
    "mode_changes",
)
"""Columns of the CSV: the run's identity, status, then its metrics (``ecodrive.report.metrics``)."""


def rows_to_csv(rows: Iterable[Mapping[str, Any]]) -> str:
    """The rows as CSV text with :data:`ROW_COLUMNS`."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(ROW_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else r.get(k) for k in ROW_COLUMNS})
    return buf.getvalue()


def _num(row: Mapping[str, Any], key: str) -> float:
    v = row.get(key)
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return x


def _agg(values: list[float], how: str) -> float:
    xs = [x for x in values if math.isfinite(x)]
    if not xs:
        return math.nan
    return {"sum": sum(xs), "mean": sum(xs) / len(xs), "min": min(xs), "max": max(xs)}[how]


def _fmt(x: float, nd: int = 1) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{nd}f}"


def summary_table(rows: Sequence[Mapping[str, Any]], group_by: Sequence[str] = ("condition", "case")) -> str:
    """A markdown table with one line per group: runs, failures, collisions, red-light and STOP-sign violations
    (sums), mean fuel and travel time, mean time without trusted SPaT, the smallest gap and acceleration, the
    mean and largest share of time with |a| > 2 m/s^2, the mean 95th-percentile jerk and the largest jerk."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(k) for k in group_by), []).append(r)
    head = [
        *group_by,
        "runs",
        "failed",
        "collisions",
        "red-light viol.",
        "STOP viol.",
        "fuel [g]",
        "time [s]",
        "no-SPaT time [s]",
        "min gap [m]",
        "min accel [m/s2]",
        "mean share abs(a)>2",
        "max share abs(a)>2",
        "mean p95 jerk [m/s3]",
        "max jerk [m/s3]",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]

        def col(name: str, how: str, src: list[Mapping[str, Any]] = ok) -> float:
            return _agg([_num(r, name) for r in src], how)

        cells = [
            *("-" if k is None else (f"{k:g}" if isinstance(k, float) else str(k)) for k in key),
            str(len(rs)),
            str(len(rs) - len(ok)),
            _fmt(col("collisions", "sum"), 0),
            _fmt(col("red_light_violations", "sum"), 0),
            _fmt(col("stop_sign_violations", "sum"), 0),
            _fmt(col("fuel_g", "mean")),
            _fmt(col("travel_time_s", "mean")),
            _fmt(col("spat_untrusted_time_s", "mean")),
            _fmt(col("min_gap_m", "min"), 2),
            _fmt(col("min_accel_mps2", "min"), 2),
            _fmt(col("share_abs_accel_over_2_mps2", "mean"), 4),
            _fmt(col("share_abs_accel_over_2_mps2", "max"), 4),
            _fmt(col("p95_abs_jerk_mps3", "mean"), 2),
            _fmt(col("max_abs_jerk_mps3", "max")),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def totals(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Runs, failures and the summed collisions and violations of a set of rows."""
    ok = [r for r in rows if r.get("status") == "ok"]
    return {
        "runs": float(len(rows)),
        "failed": float(len(rows) - len(ok)),
        "collisions": _agg([_num(r, "collisions") for r in ok], "sum") if ok else 0.0,
        "red_light_violations": _agg([_num(r, "red_light_violations") for r in ok], "sum") if ok else 0.0,
        "stop_sign_violations": _agg([_num(r, "stop_sign_violations") for r in ok], "sum") if ok else 0.0,
    }


def all_clean(t: Mapping[str, float]) -> bool:
    """No failed run, no collision, no red-light and no STOP-sign violation in :func:`totals`."""
    return all(t[k] == 0 for k in ("failed", "collisions", "red_light_violations", "stop_sign_violations"))


def summary_line(t: Mapping[str, float], wall_s: float, csv_path: Path, md_path: Path) -> str:
    """The one-line outcome of a batch of runs (:func:`totals`), printed at the end of a command."""
    return (
        f"{int(t['runs'])} runs in {wall_s:.0f} s, {int(t['failed'])} failed; collisions {t['collisions']:g}, "
        f"red-light violations {t['red_light_violations']:g}, STOP-sign violations "
        f"{t['stop_sign_violations']:g}; wrote {csv_path} and {md_path}"
    )


def write_results(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    name: str = "faults",
    groupings: Sequence[tuple[str, Sequence[str]]] = (("By condition and case", ("condition", "case")),),
    title: str = "Fault matrix",
) -> tuple[Path, Path]:
    """Write ``OUT/NAME.csv`` and ``OUT/NAME.md`` (the totals, then one table per grouping) atomically;
    returns their paths."""
    out = Path(out_dir)
    csv_path = write_text(out / f"{name}.csv", rows_to_csv(rows))
    t = totals(rows)
    parts = [
        f"# {title}\n\n{int(t['runs'])} runs, {int(t['failed'])} failed; collisions {t['collisions']:g}, "
        f"red-light violations {t['red_light_violations']:g}, STOP-sign violations "
        f"{t['stop_sign_violations']:g}.\n"
    ]
    for heading, keys in groupings:
        parts.append(f"\n## {heading}\n\n" + summary_table(rows, keys))
    md_path = write_text(out / f"{name}.md", "".join(parts))
    return csv_path, md_path
