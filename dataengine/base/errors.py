"""Errors that reach the user as one line, never as a traceback.

Each carries where it happened (file, line, episode, field) so the CLI can print `FILE:LINE: field: msg`.
"""

from __future__ import annotations

from dataclasses import dataclass


class EngineError(Exception):
    """Base class for expected, user-facing failures (exit code 2 unless a subclass says otherwise)."""

    exit_code = 2


class ContractDoubt(EngineError):
    """Enough episodes were rejected for a contract mistake that the retained ones are not written (exit 1,
    the decisions recorded)."""

    exit_code = 1


class NothingRetained(EngineError):
    """Every episode was rejected: the decisions are recorded, but the run failed (exit 1, like a failed
    validation), since a wrong topic, file type or contract mistake looks exactly like this."""

    exit_code = 1


@dataclass(frozen=True)
class Issue:
    """One problem in one input file, printable as `FILE:LINE: field.path: message`."""

    file: str
    line: int | None
    field: str
    message: str

    def __str__(self) -> str:
        loc = f"{self.file}:{self.line}" if self.line is not None else f"{self.file}"
        field = f" {self.field}:" if self.field else ""
        return f"{loc}:{field} {self.message}"


class ContractError(EngineError):
    """A contract failed to load or validate; holds every issue found, not just the first."""

    def __init__(self, issues: list[Issue]):
        self.issues = list(issues)
        super().__init__("\n".join(str(i) for i in self.issues))


class LayoutError(EngineError):
    """The canonical layout file is inconsistent."""


class UnitError(EngineError):
    """A unit is unknown or has the wrong physical dimension for its slot."""


class KinematicsError(EngineError):
    """A URDF is missing or unreadable, or a joint or frame name is not in it."""
