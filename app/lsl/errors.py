"""Errors of the live sEMG link: a stream that cannot be found, used or kept.

They subclass the project's base class, so every face (command line, HTTP API, GUI) shows their
message unchanged.
"""

from __future__ import annotations

from app.errors import InvalidParameterError, TeachingError

__all__ = ["StreamError", "StreamFormatError", "StreamLostError", "StreamNotFoundError", "StreamScopeError"]


class StreamError(TeachingError):
    """Base class of the failures of an LSL stream."""


class StreamNotFoundError(StreamError, LookupError):
    """No LSL stream on the discovery scope matches the selector."""


class StreamFormatError(StreamError, ValueError):
    """The stream cannot carry sEMG: wrong type, text samples, too few channels, rate below 500 Hz."""


class StreamLostError(StreamError):
    """The connected stream vanished (its outlet closed or its machine went away)."""


class StreamScopeError(InvalidParameterError):
    """The LSL discovery scope is not one of the valid names or files, or was fixed already."""
