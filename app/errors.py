"""The project's exceptions: one base class, one subclass per kind of failure.

Every message says what was received and what is valid, so that the command line, the HTTP API and
the GUI can show it to the user unchanged.
"""

from __future__ import annotations

__all__ = [
    "BudgetExceededError",
    "BusyError",
    "DemonstrationError",
    "InfeasibleError",
    "InvalidParameterError",
    "SignalError",
    "SolverError",
    "StorageError",
    "TeachingError",
]


class TeachingError(Exception):
    """Base class of every error this project raises on purpose."""


class InvalidParameterError(TeachingError, ValueError):
    """A parameter is outside its valid range (rho, lambda, constraint name, rate, ...)."""


class DemonstrationError(TeachingError, ValueError):
    """A demonstration (or a file holding one) cannot be used: too short, NaN, times not increasing."""


class SignalError(TeachingError, ValueError):
    """An sEMG recording cannot be used: empty, NaN, flat, saturated, no contraction found."""


class InfeasibleError(TeachingError):
    """No spline up to the largest allowed size meets every tolerance."""


class SolverError(TeachingError):
    """A numerical solver failed; the cause is attached as ``__cause__``."""


class BudgetExceededError(TeachingError):
    """An optimization ran out of its time budget before it finished."""


class StorageError(TeachingError):
    """The recordings folder cannot be written (read-only, full, or gone); nothing was half-written.

    Attributes:
        full: the disk (or quota) is full, as opposed to the folder being unwritable.
    """

    def __init__(self, message: str, full: bool = False) -> None:
        super().__init__(message)
        self.full = full


class BusyError(TeachingError):
    """Too many optimizations are running or waiting; try again after ``retry_after_s``."""

    def __init__(self, message: str, retry_after_s: float = 1.0) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s
