"""The study's HTML report: one self-contained page (inline CSS, images by relative file name).

:func:`write_report` brings together the results table (a markdown pipe table, rendered as an HTML table), the
figures with their captions, each case's summary (fuel by both models, travel time, stops, violations, collisions,
comfort, time in each mode) and the notes. Every piece of text is escaped; the page is written atomically.
The tables are rendered by :mod:`ecodrive.report.html_tables`, the summaries by :mod:`ecodrive.report.html_summaries`;
this module lays out the page and its figures.
"""

from __future__ import annotations

import html
import os
import urllib.parse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ecodrive import __version__
from ecodrive.atomic import write_text
from ecodrive.report.html_summaries import (
    FUEL_TIME_METRICS,
    MISSING,
    SAFETY_COMFORT_METRICS,
    Metric,
    case_label,
    case_labels,
    summaries_html,
)
from ecodrive.report.html_tables import (
    PLACEHOLDERS,
    PipeTable,
    inline_markdown,
    markdown_table_html,
    parse_pipe_table,
    pipe_table_html,
)

__all__ = [
    "CSS",
    "FUEL_TIME_METRICS",
    "IMAGE_SUFFIXES",
    "MISSING",
    "PLACEHOLDERS",
    "REPORT_FILE_NAME",
    "SAFETY_COMFORT_METRICS",
    "Metric",
    "PipeTable",
    "case_label",
    "case_labels",
    "figure_items",
    "figures_html",
    "markdown_table_html",
    "parse_pipe_table",
    "pipe_table_html",
    "render_report",
    "summaries_html",
    "write_report",
]

REPORT_FILE_NAME = "report.html"
"""Name of the page inside the output folder."""
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".svg", ".jpg", ".jpeg", ".gif", ".webp")
"""File endings taken for images when telling a figure's file name from its caption."""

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
        '<ul class="notes">' + "".join(f"<li>{inline_markdown(str(n))}</li>" for n in notes) + "</ul>"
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
