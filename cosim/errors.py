"""The project's one exception hierarchy.

Every error a user can cause or meet carries structured fields (where, what, what would
be valid) so the CLI can print one clear message and pick the exit code:
``BadInput`` -> exit 2 (the user's file or arguments are wrong), ``RunFailed`` -> exit 1
(a run started and failed; partial results are kept by the caller).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = [
    "CosimError",
    "BadInput",
    "Problem",
    "ScenarioError",
    "ConnectionError",
    "FMUError",
    "FMICallError",
    "UnitError",
    "RunFailed",
    "CapabilityError",
]


class CosimError(Exception):
    """Base of every error this project raises on purpose."""

    exit_code = 1

    def __init__(self, message: str, **fields: Any) -> None:
        super().__init__(message)
        self.message = message
        self.fields = fields

    def __str__(self) -> str:
        return self.message


class BadInput(CosimError):
    """The user's input (file, argument, value) is invalid; exit code 2."""

    exit_code = 2


@dataclass(frozen=True)
class Problem:
    """One problem found in an input file.

    location: dotted path or 'line N' inside the file; message: what is wrong and what
    would be valid.
    """

    location: str
    message: str
    line: int | None = None

    def __str__(self) -> str:
        where = self.location
        if self.line is not None:
            where = f"line {self.line}: {where}" if where else f"line {self.line}"
        return f"{where}: {self.message}" if where else self.message


class ScenarioError(BadInput):
    """A scenario (or sweep, or data set) file is invalid; lists every problem found."""

    def __init__(self, path: str, problems: list[Problem]) -> None:
        lines = "\n".join(f"  {p}" for p in problems)
        super().__init__(f"{path}: {len(problems)} problem(s)\n{lines}", path=path, problems=problems)
        self.path = path
        self.problems = problems


class ConnectionError(BadInput):  # noqa: A001 - deliberately shadows the builtin inside this package
    """A connection between two units is invalid; names both ends."""

    def __init__(self, message: str, *, source: str | None = None, target: str | None = None) -> None:
        super().__init__(message, source=source, target=target)
        self.source = source
        self.target = target


class FMUError(BadInput):
    """An FMU file cannot be used (missing, not co-simulation, bad model description)."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message, path=path)
        self.path = path


class CapabilityError(BadInput):
    """A unit lacks a capability the chosen algorithm needs (e.g. state rollback)."""

    def __init__(self, message: str, *, unit: str, capability: str) -> None:
        super().__init__(message, unit=unit, capability=capability)
        self.unit = unit
        self.capability = capability


class RunFailed(CosimError):
    """A run started and could not finish; partial results are kept."""

    exit_code = 1


class FMICallError(RunFailed):
    """An FMI call returned a status other than OK/warning."""

    def __init__(self, *, instance: str, function: str, status: str, log: str = "") -> None:
        msg = f"{instance}: {function} returned {status}"
        if log:
            msg += f"\n  FMU log: {log}"
        super().__init__(msg, instance=instance, function=function, status=status)
        self.instance = instance
        self.function = function
        self.status = status


class UnitError(RunFailed):
    """A unit failed while stepping (diverged, raised, or asked to stop)."""

    def __init__(self, message: str, *, unit: str, time: float | None = None) -> None:
        super().__init__(message, unit=unit, time=time)
        self.unit = unit
        self.time = time


