"""Markdown pipe tables -> HTML: the results table of the report (Table 1) as the experiments write it.

Only what the tables use is rendered: a header and its ``|---|:--:|`` separator (alignments), body rows, and
inline ``**bold**`` and ```code``` in the escaped cell text; other lines become paragraphs. A column whose cells
are all numbers (placeholders such as ``n/a`` aside) is right-aligned.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from dataclasses import dataclass

PLACEHOLDERS: frozenset[str] = frozenset({"-", "–", "—", "n/a", "N/A", ""})
"""Table cells that stand for "no value"; they do not decide whether a column is numeric."""

_SEPARATOR_CELL = re.compile(r"^\s*:?-+:?\s*$")
_NUMBER = re.compile(r"^[+\-−]?(\d[\d,]*)?(\.\d+)?\s*(%|[a-zA-Z/%]{0,6})$")
_CELL_SPLIT = re.compile(r"(?<!\\)\|")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_CODE = re.compile(r"`([^`]+)`")


def _cells(line: str) -> list[str]:
    text = line.strip()
    if text.startswith("|"):
        text = text[1:]
    if text.endswith("|") and not text.endswith("\\|"):
        text = text[:-1]
    return [c.strip().replace("\\|", "|") for c in _CELL_SPLIT.split(text)]


def inline_markdown(text: str) -> str:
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
        parts += [f"<th{cls(j)}>{inline_markdown(c)}</th>" for j, c in enumerate(table.header)]
        parts.append("</tr></thead>")
    parts.append("<tbody>")
    for row in table.rows:
        parts.append(
            "<tr>" + "".join(f"<td{cls(j)}>{inline_markdown(c)}</td>" for j, c in enumerate(row)) + "</tr>"
        )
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
            out.append("<p>" + inline_markdown(" ".join(para)) + "</p>")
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
