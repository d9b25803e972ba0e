"""Exceptions raised by flatpush."""

from __future__ import annotations

__all__ = ["FlatpushError", "InfeasibleError", "InvalidInputError", "SolverError"]


class FlatpushError(Exception):
    """Base class of every error that flatpush raises on purpose."""


class InvalidInputError(FlatpushError, ValueError):
    """A parameter is out of its domain; the message names it and says what was expected."""


class InfeasibleError(FlatpushError):
    """A problem is well posed but has no solution (e.g. the goal lies inside an obstacle)."""


class SolverError(FlatpushError):
    """A numerical solver failed to produce a result that passes verification."""
