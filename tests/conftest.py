"""Shared builders for the tests."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.interpolate

from app.splines import Demonstration, clamped_uniform_knots
from app.synthetic import obstacle_course


def wavy_samples(n: int = 400, seed: int = 0, noise: float = 2e-3) -> tuple[np.ndarray, np.ndarray]:
    """u in [0, 1] and a noisy 3-D curve with a corner, shape (n,) and (n, 3)."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 1.0, n)
    corner = np.abs(u - 0.5)
    q = np.c_[0.3 * np.sin(2 * np.pi * u), 0.2 * np.cos(3 * u), 0.25 * corner] + noise * rng.normal(size=(n, 3))
    return u, q


def lsq_deviations(u: np.ndarray, q: np.ndarray, n_control_points: int) -> np.ndarray:
    """Shape (n, 3): s(u_j) - q_j of the end-interpolating least-squares cubic spline (Alg. 1's fit),
    computed independently with scipy's design matrix and a dense least-squares solve."""
    knots = clamped_uniform_knots(n_control_points)
    B = scipy.interpolate.BSpline.design_matrix(u, knots, 3).toarray()
    full = np.zeros((n_control_points, 3))
    full[[0, -1]] = q[[0, -1]]
    full[1:-1], *_ = np.linalg.lstsq(B[:, 1:-1], q - B @ full, rcond=None)
    return B @ full - q


@pytest.fixture(scope="session")
def course_demo() -> Demonstration:
    """A 20 s synthetic obstacle course at 100 Hz with active constraints."""
    d = obstacle_course(n_samples=2000, duration=20.0, seed=3)
    return Demonstration(d.t, d.position, stiffness=d.stiffness)
