"""Orientation as rotation vectors relative to a reference orientation (paper 000 Sec. V-B).

The paper smooths roll-pitch-yaw angles; rotation vectors r_j = log(R_ref^T R_j) relative to the
mean orientation have no wrap-around and no gimbal lock as long as every orientation stays within
a half-turn of the reference, which holds for a teaching task by a wide margin (checked).
Quaternions are (w, x, y, z), Hamilton convention, as in the demonstration CSV.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from app.errors import DemonstrationError

__all__ = [
    "angular_velocity",
    "rotation_matrices",
    "mean_quaternion",
    "quaternions_from_rotation_vectors",
    "rotation_vectors",
]

_MAX_ANGLE = np.deg2rad(170.0)


def _rotation(quaternions: np.ndarray) -> Rotation:
    wxyz = np.atleast_2d(quaternions)
    return Rotation.from_quat(wxyz[:, [1, 2, 3, 0]])


def mean_quaternion(quaternions: np.ndarray) -> np.ndarray:
    """The chordal mean orientation: the principal eigenvector of sum q q^T (sign-invariant).

    Args:
        quaternions: Shape (n, 4), unit (w, x, y, z); signs may flip between rows.

    Returns:
        Shape (4,), a unit quaternion with w >= 0.
    """
    q = quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)
    _, vectors = np.linalg.eigh(q.T @ q)
    mean = vectors[:, -1]
    return mean if mean[0] >= 0 else -mean


def rotation_vectors(quaternions: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """r_j = log(R_ref^T R_j) [rad], shape (n, 3).

    Raises:
        DemonstrationError: an orientation is more than 170 degrees from the reference, where the
            rotation vector would approach its wrap-around.
    """
    relative = _rotation(reference).inv() * _rotation(quaternions)
    vectors = relative.as_rotvec()
    angles = np.linalg.norm(vectors, axis=1)
    worst = int(np.argmax(angles))
    if angles[worst] > _MAX_ANGLE:
        raise DemonstrationError(
            f"sample {worst} is rotated {np.rad2deg(angles[worst]):.0f} degrees from the mean "
            "orientation; orientations must stay within 170 degrees of it"
        )
    return vectors


def quaternions_from_rotation_vectors(vectors: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """q_ref * exp(r), shape (n, 4), unit (w, x, y, z), sign chosen continuous along the rows."""
    xyzw = (_rotation(reference) * Rotation.from_rotvec(vectors)).as_quat()
    q = xyzw[:, [3, 0, 1, 2]]
    # Continuous sign: flip a row when it points away from its predecessor.
    signs = np.ones(len(q))
    dots = np.sum(q[1:] * q[:-1], axis=1)
    signs[1:] = np.cumprod(np.where(dots < 0, -1.0, 1.0))
    q *= signs[:, None]
    return q if q[0, 0] >= 0 else -q


def angular_velocity(vectors: np.ndarray, rates: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """World-frame angular velocity of R(t) = R_ref Exp(r(t)): omega = R_ref J_l(r) r_dot.

    Args:
        vectors: Shape (n, 3), r [rad].
        rates: Shape (n, 3), dr/dt [rad/s].
        reference: Shape (4,), q_ref.

    Returns:
        Shape (n, 3) [rad/s].
    """
    theta = np.linalg.norm(vectors, axis=1)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    cross1 = np.cross(vectors, rates)
    cross2 = np.cross(vectors, cross1)
    body = rates + a[:, None] * cross1 + b[:, None] * cross2  # J_l(r) r_dot
    return _rotation(reference).apply(body)


def rotation_matrices(quaternions: np.ndarray) -> np.ndarray:
    """Shape (n, 3, 3) from unit (w, x, y, z) quaternions, shape (n, 4)."""
    return _rotation(quaternions).as_matrix()
