"""Refusing an export too large for its parameters (rows, a re-timed law's duration) before any IK.

The export's rows are duration x rate (MAX_EXPORT_ROWS) and a re-timed law's duration is at most
MAX_TIMED_SECONDS (for ``constant-speed`` estimated as path length / speed).
"""

from __future__ import annotations

import numpy as np

from app.errors import InvalidParameterError
from app.robot.config import ExportConfig
from app.robot.placed_path import PlacedPath
from app.robot.timing import MAX_TIMED_SECONDS, TimeLawName, check_timed_duration
from app.splines.sampling import MAX_EXPORT_ROWS, MAX_RATE_HZ

__all__ = ["check_export_size", "check_sizes"]


def _export_rate(options: ExportConfig, demo) -> float:
    """The export's rate [Hz]: the one asked for, else the demonstration's mean rate."""
    return options.rate_hz or (demo.n_samples - 1) / demo.duration


def check_sizes(path: PlacedPath, options: ExportConfig, demo) -> None:
    """Refuse, from the parameters and the path alone, an export whose time law or rows would be too large.

    The duration is known exactly for the demonstration's timing and bounded below for the others:
    ``scaled`` only stretches the demonstration's, ``constant-speed`` moves along the path length at
    most at ``speed``. Rows are duration x rate (at the demonstration's own samples: their count).
    The limits are MAX_TIMED_SECONDS for a re-timed law and MAX_EXPORT_ROWS for an export.

    Raises:
        InvalidParameterError: what is too large, and which speed or rate would fit.
    """
    name = options.time_law
    duration, advice = demo.duration, ""
    if name is TimeLawName.CONSTANT_SPEED:
        length = float(path.length()[0][-1])
        duration = length / options.speed
        if not duration <= MAX_TIMED_SECONDS:
            check_timed_duration(
                name,
                duration,
                f"choose a speed >= {_up(length / MAX_TIMED_SECONDS):g} m/s",
                f" ({length:.3g} m at {options.speed:.3g} m/s)",
            )
    elif name is TimeLawName.TIME_OPTIMAL:
        return  # bounded by the Panda's limits; checked on TOPP-RA's profile before it is tabulated
    if name is TimeLawName.DEMONSTRATION and options.rate_hz is None:
        return  # the demonstration's own samples (a file holds at most app.io.MAX_ROWS)
    rate = _export_rate(options, demo)
    if not 0 < rate <= MAX_RATE_HZ:
        return  # an invalid rate is refused with its own message when the samples are taken
    rows = np.floor(duration * rate + 1e-9) + 1
    if rows > MAX_EXPORT_ROWS:
        if name is TimeLawName.CONSTANT_SPEED:
            advice = f", or a speed >= {_up(options.speed * rows / MAX_EXPORT_ROWS):g} m/s"
        least = "at least " if name is not TimeLawName.DEMONSTRATION else ""
        raise InvalidParameterError(
            f"the export would last {least}{duration:.4g} s at {rate:.4g} Hz: {rows:.4g} rows, more than the "
            f"{MAX_EXPORT_ROWS} an export may have; choose a rate <= {_down((MAX_EXPORT_ROWS - 1) / duration):g} Hz"
            f"{advice}"
        )


def check_export_size(result, options: ExportConfig) -> None:
    """Refuse an export too large for its parameters (rows, a re-timed law's duration) before any IK.

    Args:
        result: an app.splines OptimizationResult.
        options: the export (its rate included).

    Raises:
        InvalidParameterError: as :func:`check_sizes`.
    """
    check_sizes(PlacedPath(result, options.placement), options, result.demonstration)


def _down(value: float, digits: int = 3) -> float:
    """value rounded down to digits significant digits (a bound that still fits when shown)."""
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return float(np.floor(value / scale) * scale)


def _up(value: float, digits: int = 3) -> float:
    """value rounded up to digits significant digits."""
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return float(np.ceil(value / scale) * scale)
