"""Shared builders for the tests."""

from __future__ import annotations

import numpy as np
import pytest

from app.splines import Demonstration
from app.synthetic import obstacle_course


def wavy_samples(n: int = 400, seed: int = 0, noise: float = 2e-3) -> tuple[np.ndarray, np.ndarray]:
    """u in [0, 1] and a noisy 3-D curve with a corner, shape (n,) and (n, 3)."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 1.0, n)
    corner = np.abs(u - 0.5)
    q = np.c_[0.3 * np.sin(2 * np.pi * u), 0.2 * np.cos(3 * u), 0.25 * corner] + noise * rng.normal(size=(n, 3))
    return u, q


@pytest.fixture(scope="session")
def course_demo() -> Demonstration:
    """A 20 s synthetic obstacle course at 100 Hz with active constraints."""
    d = obstacle_course(n_samples=2000, duration=20.0, seed=3)
    return Demonstration(d.t, d.position, stiffness=d.stiffness)
