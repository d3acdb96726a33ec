"""One exception type per kind of failure; the CLI maps them to exit codes (2 bad input, 1 failed run)."""

from __future__ import annotations


class EcodriveError(Exception):
    """Base class of every error ecodrive raises on purpose."""

    exit_code = 1


class ScenarioError(EcodriveError):
    """A scenario file (or a value derived from one) is invalid: names the file, the key and the reason."""

    exit_code = 2

    def __init__(self, file: str, key: str, reason: str) -> None:
        self.file = file
        self.key = key
        self.reason = reason
        super().__init__(f"{file}: {key}: {reason}")


class UsageError(EcodriveError):
    """A command-line argument is invalid."""

    exit_code = 2


class InfeasibleProblem(EcodriveError):
    """An optimisation problem has no feasible solution; the message names the constraint and position."""

    exit_code = 1

    def __init__(self, constraint: str, position_m: float, detail: str = "") -> None:
        self.constraint = constraint
        self.position_m = position_m
        msg = f"infeasible: {constraint} at s = {position_m:.1f} m"
        super().__init__(msg + (f" ({detail})" if detail else ""))


class SimulationError(EcodriveError):
    """A simulation could not be built, started or completed (SUMO missing, netconvert failed, crash...)."""

    exit_code = 1
