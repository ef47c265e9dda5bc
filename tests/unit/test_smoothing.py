"""The closed-form smoothing spline (eq. 23) is the minimizer of eq. (5)."""

import numpy as np
import pytest
import scipy.optimize

from app.splines import SplineFitProblem, smoothing_spline
from tests.conftest import wavy_samples


def _dense_design(problem: SplineFitProblem) -> np.ndarray:
    return problem.design.toarray()


@pytest.mark.parametrize("lam", [0.0, 1e-6, 1e-3])
def test_closed_form_agrees_with_stacked_least_squares(lam):
    """Eq. (23) equals an independent lstsq of [sqrt(W) B; sqrt(lam) L] with G = L^T L."""
    u, q = wavy_samples(300)
    w = np.random.default_rng(0).uniform(0.5, 2.0, len(u))
    problem = SplineFitProblem(u, q, w, 15)
    solution = problem.solve(lam)
    B = _dense_design(problem)
    G = problem.gram
    eigval, eigvec = np.linalg.eigh(G)
    L = (eigvec * np.sqrt(np.clip(eigval, 0, None))).T  # G = L^T L
    ends = np.zeros((15, 3))
    ends[[0, -1]] = q[[0, -1]]
    A = np.vstack([np.sqrt(w)[:, None] * B[:, 1:-1], np.sqrt(lam) * L[:, 1:-1]])
    rhs = np.vstack([np.sqrt(w)[:, None] * (q - B @ ends), -np.sqrt(lam) * (L @ ends)])
    interior, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    np.testing.assert_allclose(solution[1:-1], interior, rtol=1e-8, atol=1e-10)


def test_gradient_vanishes_at_the_solution():
    """Finite-difference gradient of J = J1 + lam J2 is zero at the closed-form solution."""
    u, q = wavy_samples(200, seed=1)
    problem = SplineFitProblem(u, q, np.ones(len(u)), 10)
    lam = 1e-4
    solution = problem.solve(lam)
    h = 1e-6
    for i in range(1, 9):
        for c in range(3):
            plus, minus = solution.copy(), solution.copy()
            plus[i, c] += h
            minus[i, c] -= h
            grad = (problem.cost(plus, lam) - problem.cost(minus, lam)) / (2 * h)
            assert abs(grad) < 1e-7


def test_agrees_with_a_generic_optimizer():
    """BFGS on J from a perturbed start reaches the same cost as the closed form."""
    u, q = wavy_samples(150, seed=2)
    problem = SplineFitProblem(u, q, np.ones(len(u)), 8)
    lam = 1e-3
    closed = problem.solve(lam)

    def cost(x):
        full = closed.copy()
        full[1:-1] = x.reshape(6, 3)
        return problem.cost(full, lam)

    start = closed[1:-1].ravel() + 0.05
    found = scipy.optimize.minimize(cost, start, method="BFGS", options={"gtol": 1e-12})
    assert found.fun == pytest.approx(problem.cost(closed, lam), rel=1e-8)


def test_end_samples_are_interpolated():
    """p_0 = q_0 and p_N = q_n, so the spline passes through the first and last sample."""
    u, q = wavy_samples(100)
    spline = smoothing_spline(u, q, 12, 1e-2)
    np.testing.assert_allclose(spline.evaluate(np.array([0.0, 1.0])), q[[0, -1]], atol=1e-13)


def test_larger_lambda_never_roughens():
    """J2 decreases and J1 increases as lambda grows (the smoothing trade-off)."""
    u, q = wavy_samples(300)
    problem = SplineFitProblem(u, q, np.ones(len(u)), 25)
    values = [
        (problem.approximation_error(P), problem.roughness(P))
        for P in (problem.solve(lam) for lam in (0, 1e-6, 1e-4, 1e-2))
    ]
    j1, j2 = zip(*values, strict=True)
    assert all(a <= b * (1 + 1e-12) for a, b in zip(j1, j1[1:], strict=False))
    assert all(a >= b * (1 - 1e-12) for a, b in zip(j2, j2[1:], strict=False))
