"""One exception type per kind of failure, and how a command maps them to exit codes (2 bad input, 1 failed run,
130 interrupted), with every error on one line: :class:`OneLineParser` and :func:`run_command` are shared by the
``ecodrive`` command and the experiments' own entry points (the fault matrix, the soak)."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn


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


class ProblemTooLarge(EcodriveError):
    """An optimisation problem too large to set up (the grid would not fit in memory): the message says its size,
    the limit and the settings that make it."""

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


class OneLineParser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def run_command(args: argparse.Namespace, prog: str = "ecodrive") -> int:
    """Call ``args.func(args)`` and return its exit code; an :class:`EcodriveError` is printed on one line
    (``PROG: error: ...``) and gives its ``exit_code``, an interruption 130."""
    try:
        return int(args.func(args))
    except EcodriveError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
