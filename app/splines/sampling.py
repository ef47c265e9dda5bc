"""Sampling the optimized splines in time: the one place that turns a rate into sample times."""

from __future__ import annotations

import numpy as np

from app.errors import InvalidParameterError
from app.parameters import ParameterSpec
from app.splines.bspline import BSpline
from app.splines.orientation import angular_velocity, quaternions_from_rotation_vectors

__all__ = ["MAX_EXPORT_ROWS", "MAX_RATE_HZ", "RATE", "sample_count", "sample_times", "sample_trajectory"]

MAX_RATE_HZ = 2000.0  # the largest export rate
RATE = ParameterSpec(
    name="rate_hz", default=None, help="sample rate of the export", unit="Hz", low=0.0, low_open=True,
    high=MAX_RATE_HZ, key="rate", flag="--rate",
)  # fmt: skip
"""The export rate as a declared parameter: ``--rate`` on the command line, ``rate`` over HTTP."""
MAX_EXPORT_ROWS = 5_000_000  # rows = duration x rate; larger exports are refused before allocation


def sample_count(duration: float, rate_hz: float) -> int:
    """How many samples t0, t0 + 1/rate, ... up to t0 + duration there are, checked before anything is allocated.

    Args:
        duration: the span to cover [s], >= 0.
        rate_hz: the rate [Hz], in (0, MAX_RATE_HZ].

    Returns:
        floor(duration * rate) + 1 (inclusive to 1e-9 of a step).

    Raises:
        InvalidParameterError: the rate is out of range, or the export would exceed MAX_EXPORT_ROWS.
    """
    RATE.check(rate_hz)
    rows = np.floor(duration * rate_hz + 1e-9) + 1
    if not rows <= MAX_EXPORT_ROWS:
        raise InvalidParameterError(
            f"{duration:g} s at {rate_hz:g} Hz is {rows:.0f} rows, more than the {MAX_EXPORT_ROWS} an export may have; "
            f"choose a rate <= {MAX_EXPORT_ROWS / max(duration, 1e-9):.3g} Hz"
        )
    return int(rows)


def sample_times(t0: float, duration: float, rate_hz: float) -> np.ndarray:
    """Times t0, t0 + 1/rate, ... up to t0 + duration (inclusive to 1e-9 of a step).

    Args:
        t0: the first time [s].
        duration: the span to cover [s], >= 0.
        rate_hz: the rate [Hz], in (0, MAX_RATE_HZ].

    Returns:
        Shape (sample_count(duration, rate_hz),), in [s].

    Raises:
        InvalidParameterError: the rate is out of range, or the export would exceed MAX_EXPORT_ROWS.
    """
    return t0 + np.arange(sample_count(duration, rate_hz)) / rate_hz


def sample_trajectory(
    t0: float,
    duration: float,
    position: BSpline,
    orientation: tuple[BSpline, np.ndarray] | None,
    times: np.ndarray,
) -> dict[str, np.ndarray]:
    """Trajectory CSV columns of splines over u = (t - t0) / duration (docs/formats.md).

    Args:
        t0, duration: the demonstration's start and length [s].
        position: the position spline.
        orientation: (rotation-vector spline, reference quaternion) or None.
        times: Shape (k,), when to sample [s].
    """
    u = np.clip((times - t0) / duration, 0.0, 1.0)
    pos, vel, acc = (position.evaluate(u, r) / duration**r for r in range(3))
    columns = {"t": np.asarray(times, dtype=float)}
    for name, values in (("", pos), ("v", vel), ("a", acc)):
        for axis, label in enumerate("xyz"):
            columns[name + label] = values[:, axis]
    if orientation is not None:
        spline, reference = orientation
        vectors = spline.evaluate(u)
        quat = quaternions_from_rotation_vectors(vectors, reference)
        omega = angular_velocity(vectors, spline.evaluate(u, 1) / duration, reference)
        for axis, label in enumerate(("qw", "qx", "qy", "qz")):
            columns[label] = quat[:, axis]
        for axis, label in enumerate(("wx", "wy", "wz")):
            columns[label] = omega[:, axis]
    return columns
