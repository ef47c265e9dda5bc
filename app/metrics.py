"""Figures of merit used across the project.

Paper 000: J1 (eq. 16), speed and acceleration peaks (Table II), jerk MAV / MHAV (Sec. VI-D).
Paper 001: the dimensionless squared jerk DSJ (eq. 21) in the paper's form and in a
rate-independent form, and the force figures of Fig. 5 and Fig. 6 (d|F|/dt, d angle(F)/dt,
||F|| - |F_tau|).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "approximation_error",
    "dsj",
    "dsj_rate_independent",
    "finite_difference_derivatives",
    "force_angle_rate",
    "force_magnitude_rate",
    "force_off_tangent",
    "jerk_mav_mhav",
    "moving_average",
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


def _third_difference(signal: np.ndarray, dt: float) -> np.ndarray:
    values = np.asarray(signal, dtype=float)
    values = values[:, None] if values.ndim == 1 else values
    if values.shape[0] < 4:
        raise ValueError(f"a jerk needs at least 4 samples, got {values.shape[0]}")
    return np.diff(values, n=3, axis=0) / dt**3


def dsj(signal: np.ndarray, dt: float, length: float) -> float:
    """Dimensionless squared jerk as printed in paper 001, eq. (21): tau * sum_t ||jerk_t||^2.

    tau = (T - t0)^5 / L^2. The jerk is the third time derivative of ``signal`` by finite
    differences (the printed formula shows a second derivative; a squared-jerk measure needs the
    third). The sum runs over samples without a dt factor, as printed, so the value grows as 1 / dt
    with the sampling rate: compare it only between runs at the same rate (see
    :func:`dsj_rate_independent`).

    Args:
        signal: Shape (k,) or (k, d), sampled at dt; [m] for a position, the phase s [m].
        dt: sample period [s].
        length: L, the path length [m].
    """
    jerk = _third_difference(signal, dt)
    duration = dt * (np.asarray(signal).shape[0] - 1)
    return float(duration**5 / length**2 * np.sum(jerk * jerk))


def dsj_rate_independent(signal: np.ndarray, dt: float, length: float) -> float:
    """DSJ with the sum replaced by the integral: (T - t0)^5 / L^2 * integral ||jerk||^2 dt.

    This is the usual dimensionless squared jerk; it equals ``dt * dsj(...)``, does not depend
    on the sampling rate once the signal is resolved, and is 720 for a minimum-jerk rest-to-rest
    move of length L (the minimum over all such moves).

    Args:
        signal: Shape (k,) or (k, d), sampled at dt.
        dt: sample period [s].
        length: L [m].
    """
    return dt * dsj(signal, dt, length)


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average over ``window`` samples ('valid' part only).

    Args:
        values: Shape (k,) or (k, d).
        window: samples in the window (paper 001 uses 20 before DSJ(x)).

    Returns:
        Shape (k - window + 1,) or (k - window + 1, d).
    """
    values = np.asarray(values, dtype=float)
    kernel = np.ones(int(window)) / int(window)
    if values.ndim == 1:
        return np.convolve(values, kernel, "valid")
    return np.stack([np.convolve(values[:, c], kernel, "valid") for c in range(values.shape[1])], axis=1)


def force_magnitude_rate(force: np.ndarray, dt: float) -> np.ndarray:
    """|d||F||/dt| between consecutive samples (paper 001 Fig. 5(d)).

    Args:
        force: Shape (k, 3) [N], sampled at dt [s].

    Returns:
        Shape (k - 1,) [N/s].
    """
    magnitude = np.linalg.norm(np.asarray(force, dtype=float), axis=1)
    return np.abs(np.diff(magnitude)) / dt


def force_angle_rate(force: np.ndarray, dt: float, min_force: float = 1e-6) -> np.ndarray:
    """Rate of change of the force direction, d angle(F)/dt (paper 001 Fig. 5(c), 5(e)).

    The angle between consecutive force vectors, atan2(||F_k x F_k+1||, F_k . F_k+1), divided by
    dt: the 3-D form of the rate of the force's argument, independent of the frame. Samples where
    either force is below ``min_force`` have no direction and give NaN.

    Args:
        force: Shape (k, 3) [N], sampled at dt [s].
        min_force: smallest force with a direction [N].

    Returns:
        Shape (k - 1,) [rad/s], >= 0 or NaN.
    """
    force = np.asarray(force, dtype=float)
    a, b = force[:-1], force[1:]
    angle = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    small = (np.linalg.norm(a, axis=1) < min_force) | (np.linalg.norm(b, axis=1) < min_force)
    return np.where(small, np.nan, angle / dt)


def force_off_tangent(force: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """||F|| - |F_tau| with F_tau = mu'^T F: the force spent holding the end effector on the curve
    rather than moving it along (paper 001 Fig. 6(d)).

    Args:
        force: Shape (k, 3) [N].
        tangent: Shape (k, 3), mu'(s_t), normalized here.

    Returns:
        Shape (k,) [N], >= 0.
    """
    force = np.asarray(force, dtype=float)
    tangent = np.asarray(tangent, dtype=float)
    unit = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
    return np.linalg.norm(force, axis=1) - np.abs(np.einsum("ij,ij->i", unit, force))
