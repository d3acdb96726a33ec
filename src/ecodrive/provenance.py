"""Which ecodrive code produced a result: a fingerprint of the installed package's source.

A sweep's runs are only comparable when the same code produced them. The fingerprint is a SHA-256 over the
package's Python sources and built-in scenario files (paths and contents) as found on disk when first asked,
so any edit, upgrade or checkout of ecodrive changes it, and two processes (a sweep and its workers, possibly on
other machines of a Dask cluster) can tell whether they run the same ecodrive. It does not cover the
dependencies (SUMO, numpy, ...); of those, the project's requirements pin only SUMO's version (1.28.*).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

FINGERPRINT_SUFFIXES: tuple[str, ...] = (".py", ".toml")
"""The files that make up ecodrive's behaviour: its modules and its built-in scenarios."""
FINGERPRINT_LENGTH = 16
"""Hex digits kept of the SHA-256 (64 bits: collisions between two versions are not a concern)."""


def fingerprint_tree(root: Path) -> str:
    """SHA-256 (shortened) over the relative paths and contents of the source files under ``root``."""
    h = hashlib.sha256()
    files = sorted(
        p for p in root.rglob("*") if p.suffix in FINGERPRINT_SUFFIXES and "__pycache__" not in p.parts
    )
    for path in files:
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:FINGERPRINT_LENGTH]


@functools.cache
def code_fingerprint() -> str:
    """The fingerprint of the ecodrive package this process imported (computed once per process)."""
    return fingerprint_tree(Path(__file__).resolve().parent)
