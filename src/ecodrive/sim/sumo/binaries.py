"""Finding SUMO's programs (``sumo``, ``sumo-gui``, ``netconvert``) and running them with actionable errors.

Lookup order: an explicit folder passed by the caller, then the folder named by the environment variable
``ECODRIVE_SUMO_BIN_DIR``, then :func:`sumolib.checkBinary` (``$SUMO_HOME/bin`` or the ``eclipse-sumo``
package). Setting ``ECODRIVE_SUMO_BIN_DIR`` to a folder makes ecodrive use only that folder (no fallback),
which is also how a test points the lookup at a missing installation.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from ecodrive.errors import SimulationError

BIN_DIR_ENV = "ECODRIVE_SUMO_BIN_DIR"
"""Environment variable naming the folder that holds ``sumo``, ``sumo-gui`` and ``netconvert``."""

INSTALL_HINT = 'install SUMO with `pip install "eclipse-sumo==1.28.*" "libsumo==1.28.*" "sumolib==1.28.*"`'
"""What a user can do when SUMO is missing."""


def find_binary(name: str, bin_dir: Path | str | None = None) -> Path:
    """The path of SUMO program ``name``; raises :class:`SimulationError` naming where it looked."""
    folder = bin_dir if bin_dir is not None else os.environ.get(BIN_DIR_ENV) or None
    if folder is not None:
        candidate = Path(folder) / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
        source = "the bin_dir argument" if bin_dir is not None else f"${BIN_DIR_ENV}"
        raise SimulationError(
            f"SUMO program {name!r} not found in {folder} (from {source}): point {BIN_DIR_ENV} at the folder "
            f"holding SUMO's programs, or unset it to use the installed eclipse-sumo package"
        )
    try:
        import sumolib
    except ImportError:
        found = shutil.which(name)
        if found:
            return Path(found)
        raise SimulationError(
            f"SUMO program {name!r} not found (sumolib is not installed): {INSTALL_HINT}"
        ) from None
    found = sumolib.checkBinary(name)
    path = Path(found) if os.path.sep in found else Path(shutil.which(found) or found)
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise SimulationError(
            f"SUMO program {name!r} not found ($SUMO_HOME/bin, the eclipse-sumo package, PATH): "
            f"{INSTALL_HINT}, "
            f"or set {BIN_DIR_ENV}"
        )
    return path


def run_tool(args: list[str], what: str, cwd: Path, timeout_s: float = 300.0) -> str:
    """Run a SUMO program; return its output, or raise :class:`SimulationError` with its last lines."""
    env = dict(os.environ)
    try:
        proc = subprocess.run(
            args, cwd=cwd, capture_output=True, text=True, timeout=timeout_s, check=False, env=env
        )
    except FileNotFoundError:
        raise SimulationError(f"{what}: cannot execute {args[0]} (not found): {INSTALL_HINT}") from None
    except PermissionError:
        raise SimulationError(f"{what}: cannot execute {args[0]} (permission denied)") from None
    except subprocess.TimeoutExpired:
        raise SimulationError(f"{what}: {Path(args[0]).name} did not finish within {timeout_s:g} s") from None
    except OSError as exc:
        raise SimulationError(f"{what}: cannot execute {args[0]}: {exc}") from None
    output = (proc.stdout or "") + (proc.stderr or "")
    if proc.returncode != 0:
        lines = [ln for ln in output.splitlines() if ln.strip() and "SUMO_HOME" not in ln]
        tail = "\n".join(lines[-8:]) or "(no output)"
        raise SimulationError(
            f"{what}: {Path(args[0]).name} failed with exit code {proc.returncode}:\n{tail}"
        )
    return output
