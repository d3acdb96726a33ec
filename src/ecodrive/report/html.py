"""The study's HTML report: one self-contained page (inline CSS, images by relative file name).

:func:`write_report` brings together the results table (a markdown pipe table, rendered as an HTML table), the
figures with their captions, each case's summary (fuel by both models, travel time, stops, violations, collisions,
comfort, time in each mode) and the notes. Every piece of text is escaped; the page is written atomically.
"""

from __future__ import annotations

import html
import math
import os
import re
import urllib.parse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ecodrive import __version__
from ecodrive.atomic import write_text

REPORT_FILE_NAME = "report.html"
"""Name of the page inside the output folder."""
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".svg", ".jpg", ".jpeg", ".gif", ".webp")
"""File endings taken for images when telling a figure's file name from its caption."""
PLACEHOLDERS: frozenset[str] = frozenset({"-", "–", "—", "n/a", "N/A", ""})
"""Table cells that stand for "no value"; they do not decide whether a column is numeric."""
MISSING = "n/a"
"""Shown for a metric a run does not have (e.g. HBEFA fuel on the kinematic backend)."""

_SEPARATOR_CELL = re.compile(r"^\s*:?-+:?\s*$")
_NUMBER = re.compile(r"^[+\-−]?(\d[\d,]*)?(\.\d+)?\s*(%|[a-zA-Z/%]{0,6})$")
_CELL_SPLIT = re.compile(r"(?<!\\)\|")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_CODE = re.compile(r"`([^`]+)`")

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; color: #1d2329;
       max-width: 1220px; margin: 2rem auto; padding: 0 1.2rem; line-height: 1.45; background: #fff; }
h1 { font-size: 1.7rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.3rem; margin-top: 2.2rem; border-bottom: 2px solid #dde3ea; padding-bottom: 0.2rem; }
h3 { font-size: 1.05rem; margin-top: 1.4rem; }
p.meta { color: #5b6770; margin-top: 0; }
nav ul { list-style: none; padding: 0; display: flex; gap: 1.2rem; flex-wrap: wrap; }
nav a { color: #1f5fa8; text-decoration: none; }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; margin: 0.6rem 0 1rem; font-size: 0.92rem; }
th, td { border: 1px solid #d3dae1; padding: 0.32rem 0.6rem; vertical-align: top; }
th { background: #eef2f6; text-align: left; }
tbody tr:nth-child(even) { background: #f8fafc; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.center, th.center { text-align: center; }
td.bad { background: #fde2e1; color: #9b1c1c; font-weight: 600; }
td.na { color: #8a949c; }
figure { margin: 1.4rem 0 2rem; }
figure img { max-width: 100%; height: auto; border: 1px solid #e3e8ee; }
figcaption { font-size: 0.93rem; color: #38424a; margin-top: 0.35rem; }
figure.missing figcaption::after { content: " (image file not found next to the report)"; color: #9b1c1c; }
ul.notes li { margin: 0.3rem 0; }
ul.events { margin: 0.2rem 0 0.8rem; font-size: 0.9rem; }
code { background: #f1f4f7; padding: 0 0.2rem; border-radius: 3px; }
"""
"""Inline style sheet of the page."""


# ------------------------------------------------------------------------------------------ markdown table


def _cells(line: str) -> list[str]:
    text = line.strip()
    if text.startswith("|"):
        text = text[1:]
    if text.endswith("|") and not text.endswith("\\|"):
        text = text[:-1]
    return [c.strip().replace("\\|", "|") for c in _CELL_SPLIT.split(text)]


def _inline(text: str) -> str:
    """Escape ``text``, then render ``**bold**`` and ```code``` (the only inline markdown the tables use)."""
    out = html.escape(text, quote=True)
    out = _BOLD.sub(r"<strong>\1</strong>", out)
    return _CODE.sub(r"<code>\1</code>", out)


def _is_number(text: str) -> bool:
    plain = text.replace("*", "").strip()
    return bool(_NUMBER.match(plain)) and any(ch.isdigit() for ch in plain)


@dataclass(frozen=True)
class PipeTable:
    """A parsed markdown pipe table."""

    header: list[str]
    """Header cells (empty when the table has no separator line)."""
    alignments: list[str | None]
    """Per column: ``"left"``, ``"right"``, ``"center"`` or ``None`` (numbers right, text left)."""
    rows: list[list[str]]
    """Body cells, each row padded to the header's width."""


def parse_pipe_table(lines: Sequence[str]) -> PipeTable:
    """Parse the lines of one pipe table (``| a | b |``, a ``|---|:--:|`` separator, body rows)."""
    rows = [_cells(line) for line in lines]
    header: list[str] = []
    alignments: list[str | None] = []
    if len(rows) >= 2 and rows[1] and all(_SEPARATOR_CELL.match(c) for c in rows[1]):
        header = rows[0]
        for c in rows[1]:
            c = c.strip()
            if c.startswith(":") and c.endswith(":"):
                alignments.append("center")
            elif c.endswith(":"):
                alignments.append("right")
            elif c.startswith(":"):
                alignments.append("left")
            else:
                alignments.append(None)
        rows = rows[2:]
    width = max([len(header), *(len(r) for r in rows)], default=0)
    header = header + [""] * (width - len(header)) if header else []
    alignments = alignments + [None] * (width - len(alignments))
    body = [r + [""] * (width - len(r)) for r in rows]
    return PipeTable(header, alignments, body)


def pipe_table_html(table: PipeTable) -> str:
    """An HTML ``<table>`` of a parsed pipe table (all text escaped)."""
    classes: list[str] = []
    for j, align in enumerate(table.alignments):
        if align == "right":
            classes.append("num")
        elif align == "center":
            classes.append("center")
        elif align == "left":
            classes.append("")
        else:
            column = [r[j] for r in table.rows if r[j].strip() not in PLACEHOLDERS]
            classes.append("num" if column and all(_is_number(c) for c in column) else "")

    def cls(j: int) -> str:
        return f' class="{classes[j]}"' if classes[j] else ""

    parts = ['<div class="scroll"><table>']
    if table.header:
        parts.append("<thead><tr>")
        parts += [f"<th{cls(j)}>{_inline(c)}</th>" for j, c in enumerate(table.header)]
        parts.append("</tr></thead>")
    parts.append("<tbody>")
    for row in table.rows:
        parts.append("<tr>" + "".join(f"<td{cls(j)}>{_inline(c)}</td>" for j, c in enumerate(row)) + "</tr>")
    parts.append("</tbody></table></div>")
    return "".join(parts)


def markdown_table_html(table_md: str) -> str:
    """Render markdown holding pipe tables: table blocks become ``<table>``, other lines paragraphs."""
    out: list[str] = []
    block: list[str] = []
    para: list[str] = []

    def flush() -> None:
        if block:
            out.append(pipe_table_html(parse_pipe_table(block)))
            block.clear()
        if para:
            out.append("<p>" + _inline(" ".join(para)) + "</p>")
            para.clear()

    for raw in table_md.splitlines():
        line = raw.strip()
        if line.startswith("|"):
            if para:
                flush()
            block.append(line)
        elif not line:
            flush()
        else:
            if block:
                flush()
            para.append(line.lstrip("#").strip() if line.startswith("#") else line)
    flush()
    return "\n".join(out)


# ------------------------------------------------------------------------------------------ summaries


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


# ------------------------------------------------------------------------------------------ figures


def _is_image_name(text: str) -> bool:
    return text.strip().lower().endswith(IMAGE_SUFFIXES)


def figure_items(figures: Mapping[str, str]) -> list[tuple[str, str]]:
    """(file name, caption) pairs: each item of ``figures`` is file -> caption; an item whose value and not its
    key names an image file (``.png``, ``.svg``, ...) is read as caption -> file."""
    out = []
    for key, value in figures.items():
        if _is_image_name(str(value)) and not _is_image_name(str(key)):
            out.append((str(value), str(key)))
        else:
            out.append((str(key), str(value)))
    return out


def _relative_src(out_dir: Path, file_name: str) -> tuple[str, bool]:
    """The image's address relative to the page, and whether the file exists."""
    p = Path(file_name)
    full = p if p.is_absolute() else out_dir / p
    rel = Path(os.path.relpath(full, out_dir)) if p.is_absolute() else p
    return urllib.parse.quote(rel.as_posix(), safe="/"), full.is_file()


def figures_html(out_dir: Path, figures: Mapping[str, str]) -> str:
    """One ``<figure>`` per image with its caption; a figure whose file is missing is flagged on the page."""
    parts = []
    for k, (file_name, caption) in enumerate(figure_items(figures), start=1):
        src, exists = _relative_src(out_dir, file_name)
        cls = "" if exists else ' class="missing"'
        alt = html.escape(caption or Path(file_name).name, quote=True)
        parts.append(
            f'<figure id="figure-{k}"{cls}><a href="{html.escape(src, quote=True)}">'
            f'<img src="{html.escape(src, quote=True)}" alt="{alt}" loading="lazy"></a>'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    return "\n".join(parts) if parts else "<p>No figures.</p>"


# ------------------------------------------------------------------------------------------ the page


def render_report(
    out_dir: str | Path,
    table_md: str,
    summaries: Sequence[Mapping[str, Any]],
    figures: Mapping[str, str],
    notes: Sequence[str],
    *,
    title: str = "ecodrive: eco-driving study",
) -> str:
    """The report page as a string (see :func:`write_report`)."""
    out = Path(out_dir)
    table_part = markdown_table_html(table_md) if table_md.strip() else "<p>No results table.</p>"
    notes_part = (
        '<ul class="notes">' + "".join(f"<li>{_inline(str(n))}</li>" for n in notes) + "</ul>"
        if notes
        else "<p>No notes.</p>"
    )
    sections = [
        ("results", "Results (Table 1)", table_part),
        ("figures", "Figures", figures_html(out, figures)),
        ("summaries", "Per-case summaries", summaries_html(summaries)),
        ("notes", "Notes", notes_part),
    ]
    nav = "".join(f'<li><a href="#{sid}">{html.escape(name)}</a></li>' for sid, name, _ in sections)
    body = "\n".join(
        f'<section id="{sid}"><h2>{html.escape(name)}</h2>\n{content}\n</section>'
        for sid, name, content in sections
    )
    n_runs = len(summaries)
    meta = f"ecodrive {__version__} · {n_runs} run{'s' if n_runs != 1 else ''}"
    scenarios = sorted({str(s["scenario"]) for s in summaries if s.get("scenario")})
    if scenarios:
        meta += " · scenario " + ", ".join(scenarios)
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
        f'<header><h1>{html.escape(title)}</h1><p class="meta">{html.escape(meta)}</p>'
        f"<nav><ul>{nav}</ul></nav></header>\n<main>\n{body}\n</main>\n</body>\n</html>\n"
    )


def write_report(
    out_dir: str | Path,
    table_md: str,
    summaries: Sequence[Mapping[str, Any]],
    figures: Mapping[str, str],
    notes: Sequence[str],
    *,
    title: str = "ecodrive: eco-driving study",
) -> Path:
    """Write ``out_dir/report.html`` atomically and return its path.

    ``table_md``: the results table as a markdown pipe table (other lines become paragraphs). ``summaries``: the
    runs' summary dicts (:func:`ecodrive.report.metrics.summarise`, plus ``case_number``, ``fuel_model`` and an
    optional row ``label`` when known). ``figures``: image file name (relative to ``out_dir``) -> caption, in
    display order (see :func:`figure_items`). ``notes``: text lines. All text is escaped; in the table and the
    notes, ``**bold**`` and ```code``` are then rendered.
    """
    out = Path(out_dir)
    page = render_report(out, table_md, summaries, figures, notes, title=title)
    return write_text(out / REPORT_FILE_NAME, page)
