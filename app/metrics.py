"""Figures of merit used across the project (paper 000 eq. 16, Tables II-III, Sec. VI-D)."""

from __future__ import annotations

import numpy as np

__all__ = [
    "approximation_error",
    "finite_difference_derivatives",
    "jerk_mav_mhav",
    "motion_peaks",
]


def approximation_error(fitted: np.ndarray, samples: np.ndarray, weights: np.ndarray | None = None) -> float:
    """J1 = sum_j w_j ||s(u_j) - q_j||^2 (eq. 16).

    Args:
        fitted: Shape (n, d), s(u_j).
        samples: Shape (n, d), q_j.
        weights: Shape (n,), w_j; ones by default.
    """
    sq = np.sum((np.asarray(fitted) - np.asarray(samples)) ** 2, axis=1)
    return float(np.sum(sq if weights is None else weights * sq))


def finite_difference_derivatives(t: np.ndarray, x: np.ndarray, order: int = 3) -> list[np.ndarray]:
    """Velocity, acceleration, jerk of sampled data by repeated second-order finite differences.

    Args:
        t: Shape (n,) [s].
        x: Shape (n, d).
        order: the highest derivative.

    Returns:
        [x', x'', ...] up to ``order``, each shape (n, d).
    """
    out, current = [], np.asarray(x, dtype=float)
    for _ in range(order):
        current = np.gradient(current, t, axis=0)
        out.append(current)
    return out


def motion_peaks(velocity: np.ndarray, acceleration: np.ndarray) -> dict[str, float]:
    """Peak and mean of the norms of velocity and acceleration (paper 000 Table II)."""
    speed = np.linalg.norm(velocity, axis=1)
    accel = np.linalg.norm(acceleration, axis=1)
    return {
        "peak_speed": float(speed.max()),
        "mean_speed": float(speed.mean()),
        "peak_acceleration": float(accel.max()),
        "mean_acceleration": float(accel.mean()),
    }


def jerk_mav_mhav(jerk: np.ndarray) -> tuple[float, float]:
    """Mean absolute value and mean higher absolute value of the jerk (paper 000 Sec. VI-D).

    MAV is the mean of the rectified jerk |j| (the norm for vectors). MHAV is the mean of the
    rectified values that are outliers of their own distribution, read as the usual Tukey fence:
    greater than Q3 + 1.5 IQR. With no such value, MHAV is 0.

    Args:
        jerk: Shape (n,) or (n, d).
    """
    values = np.abs(jerk) if np.ndim(jerk) == 1 else np.linalg.norm(jerk, axis=1)
    q1, q3 = np.percentile(values, [25, 75])
    high = values[values > q3 + 1.5 * (q3 - q1)]
    return float(values.mean()), float(high.mean()) if high.size else 0.0
