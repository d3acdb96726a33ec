"""Connecting to SUMO: in this process through libsumo (one simulation per process), or as a separate process
over traci (``sumo-gui``, or several simulations in one process).

Each function starts SUMO with a command line and returns a :class:`SumoConnection`: the module or connection
to call, traci's constants, and the exceptions after which the simulation is still usable. SUMO is imported here,
when a simulation starts: importing this module needs neither libsumo nor traci.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ecodrive.errors import SimulationError
from ecodrive.sim.sumo.binaries import INSTALL_HINT


@dataclass(frozen=True)
class SumoConnection:
    """A running SUMO."""

    conn: Any
    """libsumo itself, or a traci connection."""
    constants: Any
    """``traci.constants`` (subscription variable ids)."""
    recoverable: tuple[type[BaseException], ...]
    """Exceptions after which the simulation is still usable (a failed command, not a dead SUMO)."""


def start_libsumo(args: list[str]) -> SumoConnection:
    """Start SUMO in this process with libsumo. Raises ``SimulationError``."""
    try:
        import libsumo
        import traci.constants as tc
    except ImportError as exc:
        raise SimulationError(f"libsumo is not available ({exc}): {INSTALL_HINT}") from None
    if libsumo.simulation.isLoaded():
        raise SimulationError(
            "libsumo already runs a simulation in this process (one per process): close() the other "
            "SumoBackend first, or run each simulation in its own process"
        )
    try:
        libsumo.start(args)
    except Exception as exc:
        raise SimulationError(f"SUMO failed to start: {exc}\ncommand: {' '.join(args)}") from None
    return SumoConnection(libsumo, tc, (libsumo.TraCIException,))


def start_traci(args: list[str], label: str) -> SumoConnection:
    """Start SUMO as a separate process over traci, under a connection ``label``. Raises ``SimulationError``."""
    try:
        import traci
        import traci.constants as tc
        from traci.exceptions import TraCIException
    except ImportError as exc:
        raise SimulationError(f"traci is not available ({exc}): {INSTALL_HINT}") from None
    try:
        traci.start(args, label=label)
    except Exception as exc:
        raise SimulationError(f"SUMO (traci) failed to start: {exc}\ncommand: {' '.join(args)}") from None
    return SumoConnection(traci.getConnection(label), tc, (TraCIException,))
