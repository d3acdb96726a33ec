"""The report's per-case summaries as HTML: fuel (by both models) and time, safety and comfort, the time in each
mode and the safety events of every run, each row labelled by its case (:func:`case_label`).
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

MISSING = "n/a"
"""Shown for a metric a run does not have (e.g. HBEFA fuel on the kinematic backend)."""


def _fmt(nd: int) -> Callable[[Any], str]:
    def f(x: Any) -> str:
        return f"{float(x):,.{nd}f}"

    return f


def _fmt_int(x: Any) -> str:
    return f"{int(x):d}"


@dataclass(frozen=True)
class Metric:
    """One column of a summary table."""

    key: str
    """Key in the run's summary dict."""
    label: str
    """Column header, with the unit."""
    fmt: Callable[[Any], str]
    """Formats a present value."""
    bad_if_positive: bool = False
    """Highlight a value above zero (violations, collisions)."""


FUEL_TIME_METRICS: tuple[Metric, ...] = (
    Metric("fuel_g", "fuel [g]", _fmt(1)),
    Metric("fuel_g_hbefa", "fuel, SUMO HBEFA [g]", _fmt(1)),
    Metric("fuel_l_per_100km", "fuel [L/100 km]", _fmt(2)),
    Metric("travel_time_s", "travel time [s]", _fmt(1)),
    Metric("distance_m", "distance [m]", _fmt(0)),
    Metric("stops", "stops", _fmt_int),
    Metric("idle_time_s", "idle time [s]", _fmt(1)),
    Metric("lane_changes", "lane changes", _fmt_int),
)
"""Fuel (by both models) and time columns of the per-case summary."""
SAFETY_COMFORT_METRICS: tuple[Metric, ...] = (
    Metric("collisions", "collisions", _fmt_int, bad_if_positive=True),
    Metric("red_light_violations", "red-light violations", _fmt_int, bad_if_positive=True),
    Metric("stop_sign_violations", "STOP-sign violations", _fmt_int, bad_if_positive=True),
    Metric("max_speed_over_limit_mps", "max over limit [m/s]", _fmt(2)),
    Metric("min_gap_m", "min gap [m]", _fmt(1)),
    Metric("min_ttc_s", "min TTC [s]", _fmt(1)),
    Metric("max_accel_mps2", "max accel [m/s²]", _fmt(2)),
    Metric("min_accel_mps2", "min accel [m/s²]", _fmt(2)),
    Metric("max_abs_jerk_mps3", "max |jerk| [m/s³]", _fmt(1)),
)
"""Safety and comfort columns of the per-case summary."""


def _present(x: Any) -> bool:
    return x is not None and not (isinstance(x, float) and not math.isfinite(x))


def case_label(summary: Mapping[str, Any]) -> str:
    """The run's ``label`` if it has one; else ``"3: acc"`` for a numbered paper case, else the case name
    (with the GLOSA range for SUMO's GLOSA runs)."""
    if summary.get("label"):
        return str(summary["label"])
    name = str(summary.get("case", "?"))
    number = summary.get("case_number")
    if isinstance(number, int) and not isinstance(number, bool) and number > 0:
        name = f"{number}: {name}"
    if _present(summary.get("glosa_range_m")):
        name += f" (GLOSA {float(summary['glosa_range_m']):g} m)"
    return name


def case_labels(summaries: Sequence[Mapping[str, Any]]) -> list[str]:
    """:func:`case_label` of each run, made unique (``" #2"``, ``" #3"`` for repeats) so every row is told apart."""
    seen: dict[str, int] = {}
    out = []
    for s in summaries:
        label = case_label(s)
        seen[label] = seen.get(label, 0) + 1
        out.append(label if seen[label] == 1 else f"{label} #{seen[label]}")
    return out


def _cell(summary: Mapping[str, Any], m: Metric) -> str:
    x = summary.get(m.key)
    if not _present(x):
        return f'<td class="num na">{MISSING}</td>'
    try:
        text = m.fmt(x)
        bad = m.bad_if_positive and float(x) > 0
    except (TypeError, ValueError):
        text, bad = str(x), False
    return f'<td class="num{" bad" if bad else ""}">{html.escape(text)}</td>'


def _metric_table(
    summaries: Sequence[Mapping[str, Any]], labels: Sequence[str], metrics: Sequence[Metric], fuel_label: str
) -> str:
    head = ["<th>case</th>", "<th>backend</th>"]
    for m in metrics:
        label = fuel_label if m.key == "fuel_g" else m.label
        head.append(f'<th class="num">{html.escape(label)}</th>')
    rows = []
    for s, case in zip(summaries, labels, strict=True):
        cells = [
            f"<td>{html.escape(case)}</td>",
            f"<td>{html.escape(str(s.get('backend', '')))}</td>",
        ]
        cells += [_cell(s, m) for m in metrics]
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (
        '<div class="scroll"><table><thead><tr>'
        + "".join(head)
        + "</tr></thead><tbody>"
        + "".join(rows)
        + "</tbody></table></div>"
    )


def _mode_table(summaries: Sequence[Mapping[str, Any]], labels: Sequence[str]) -> str:
    modes: list[str] = []
    for s in summaries:
        for m in s.get("mode_time_s") or {}:
            if m not in modes:
                modes.append(m)
    if not modes:
        return ""
    head = "<th>mode</th>" + "".join(f'<th class="num">{html.escape(case)}</th>' for case in labels)
    rows = []
    for m in modes:
        cells = [f"<td>{html.escape(m)}</td>"]
        for s in summaries:
            x = (s.get("mode_time_s") or {}).get(m)
            cells.append(
                f'<td class="num">{float(x):,.1f}</td>' if _present(x) else '<td class="num na">–</td>'
            )
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (
        "<h3>Time in each mode [s]</h3>"
        '<div class="scroll"><table><thead><tr>'
        + head
        + "</tr></thead><tbody>"
        + "".join(rows)
        + "</tbody></table></div>"
    )


def _events(summaries: Sequence[Mapping[str, Any]], labels: Sequence[str]) -> str:
    items = []
    for s, case in zip(summaries, labels, strict=True):
        label = html.escape(case)
        for e in s.get("red_light_violation_events") or []:
            items.append(
                f"<li>{label}: red light {html.escape(str(e.get('signal_id', '?')))} crossed at "
                f"t = {html.escape(_num(e.get('t_s')))} s</li>"
            )
        for e in s.get("stop_sign_violation_events") or []:
            items.append(
                f"<li>{label}: STOP sign {html.escape(str(e.get('stop_id', '?')))} at "
                f"s = {html.escape(_num(e.get('s_m')))} m crossed without a full stop</li>"
            )
        for pair in s.get("collision_pairs") or []:
            who = " and ".join(str(p) for p in pair)
            items.append(f"<li>{label}: collision between {html.escape(who)}</li>")
    if not items:
        return ""
    return '<h3>Safety events</h3><ul class="events">' + "".join(items) + "</ul>"


def _num(x: Any) -> str:
    try:
        return f"{float(x):.1f}"
    except (TypeError, ValueError):
        return str(x)


def summaries_html(summaries: Sequence[Mapping[str, Any]]) -> str:
    """The per-case summary section's body: fuel and time, safety and comfort, time in each mode, events."""
    if not summaries:
        return "<p>No runs.</p>"
    fuel_models = sorted({str(s["fuel_model"]) for s in summaries if s.get("fuel_model")})
    fuel_label = f"fuel, {' / '.join(fuel_models)} model [g]" if fuel_models else "fuel [g]"
    labels = case_labels(summaries)
    return "\n".join(
        part
        for part in (
            "<h3>Fuel and time</h3>",
            _metric_table(summaries, labels, FUEL_TIME_METRICS, fuel_label),
            "<h3>Safety and comfort</h3>",
            _metric_table(summaries, labels, SAFETY_COMFORT_METRICS, fuel_label),
            _mode_table(summaries, labels),
            _events(summaries, labels),
        )
        if part
    )
