"""``runs.csv``: the append-only log of a sweep, one line per finished run, durable as soon as it is written.

Each row is written with a single ``write``, then flushed and fsync'ed, and every row is one physical line
(error messages are folded onto one line), so a sweep killed at any moment leaves at most one partial last line.
:meth:`RunLog.open` drops that line (and any malformed row) and rewrites the file atomically before appending,
so the run it belonged to is simply redone. The header is written once, when the file is created; an existing
file keeps its own columns (values for columns it lacks are left out, columns it has and a row lacks are empty).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from ecodrive.atomic import write_text
from ecodrive.errors import UsageError

MAX_ERROR_CHARS = 2000
"""Error messages longer than this are cut (a SUMO error can carry pages of output) [characters]."""


def cell(value: Any) -> str:
    """The CSV text of a value: empty for ``None`` or NaN, ``true``/``false``, shortest round-trip floats."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def one_line(message: str, limit: int = MAX_ERROR_CHARS) -> str:
    """A message folded onto one line (line breaks become `` | ``) and cut to ``limit`` characters."""
    text = " | ".join(part.strip() for part in str(message).splitlines() if part.strip())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _format_line(values: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue()


class RunLog:
    """An open ``runs.csv``: its existing rows and an append handle. Use :meth:`open`; close it (or use
    ``with``) when the sweep ends."""

    def __init__(self, path: Path, columns: tuple[str, ...], rows: list[dict[str, str]], fh: IO[str]) -> None:
        self.path = path
        """The file [path]."""
        self.columns = columns
        """Its columns, in file order."""
        self.rows = rows
        """The rows read at open and appended since, as text."""
        self.dropped_lines = 0
        """Lines dropped at open (a partial last line, malformed rows)."""
        self._fh = fh

    @classmethod
    def open(cls, path: str | Path, columns: Sequence[str], required: Sequence[str] = ()) -> RunLog:
        """Open (or create with ``columns`` as header) the log at ``path``, repairing a partial last line.

        An existing file must have every column of ``required``; otherwise it is not this kind of log and a
        :class:`~ecodrive.errors.UsageError` says so.
        """
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        text = target.read_text(encoding="utf-8", errors="replace") if target.is_file() else ""
        complete = text if text.endswith("\n") else text[: text.rfind("\n") + 1]
        lines = complete.splitlines(keepends=True)
        dropped = 1 if complete != text else 0
        if not lines:
            header = tuple(columns)
            kept: list[str] = []
            rows: list[dict[str, str]] = []
            rewrite = True
        else:
            header = tuple(next(csv.reader([lines[0]])))
            missing = [c for c in required if c not in header]
            if missing:
                raise UsageError(
                    f"{target} is not a sweep log of this version of ecodrive (no column "
                    f"{', '.join(missing)}): use another --out folder"
                )
            kept, rows = [], []
            for line in lines[1:]:
                fields = next(csv.reader([line]), [])
                if len(fields) != len(header):
                    dropped += 1
                    continue
                kept.append(line)
                rows.append(dict(zip(header, fields, strict=True)))
            rewrite = dropped > 0
        if rewrite:
            write_text(target, _format_line(header) + "".join(kept))
        fh = target.open("a", encoding="utf-8", newline="")
        log = cls(target, header, rows, fh)
        log.dropped_lines = dropped
        return log

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row (values by column; missing ones empty), flushed and fsync'ed before returning."""
        values = [cell(row.get(c)) for c in self.columns]
        self._fh.write(_format_line(values))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.rows.append(dict(zip(self.columns, values, strict=True)))

    def close(self) -> None:
        """Close the append handle."""
        self._fh.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
