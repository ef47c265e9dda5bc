"""Alg. 1's search returns exactly the first N whose least-squares spline is feasible (a sequential scan's answer)."""

import numpy as np
import pytest

from app.errors import BudgetExceededError, InfeasibleError
from app.splines import ConstraintType, FitCache, paper_control_points, violation_ratios
from tests.conftest import lsq_deviations, wavy_samples


def _independent_max_deviation(u, q, n_control_points):
    """Max ||s(u_j) - q_j|| of the end-interpolating least-squares spline, via scipy's design matrix."""
    return np.linalg.norm(lsq_deviations(u, q, n_control_points), axis=1).max()


def test_search_returns_the_first_feasible_n_although_feasibility_is_not_monotone():
    """With a tolerance between two non-monotone steps, the search returns the brute-force minimum."""
    u, q = wavy_samples(250, seed=4, noise=3e-3)
    deviations = {n: _independent_max_deviation(u, q, n) for n in range(4, 60)}
    # Find a pair N < M with dev(N) < dev(M): a tolerance just above dev(N) is met at N but not at M.
    pairs = [(n, m) for n in deviations for m in deviations if m > n and deviations[n] < 0.97 * deviations[m]]
    assert pairs, "the fixture must show non-monotone feasibility (paper 000 Fig. 5)"
    n, m = pairs[0]
    rho = np.full(len(u), 1.01 * deviations[n])
    cache = FitCache(u, q, np.ones(len(u)))
    result = paper_control_points(cache, lambda d: violation_ratios(d, rho, ConstraintType.BALL), str)
    brute_force = min(k for k, v in deviations.items() if v <= rho[0])
    assert result.n_control_points == brute_force
    assert any(v > rho[0] for k, v in deviations.items() if k > brute_force), "a larger N is infeasible"
    assert result.max_violation_ratio <= 1.0


def test_cached_search_gives_the_same_answer():
    """A second search on the same cache (tolerance changed) equals a search on a fresh cache."""
    u, q = wavy_samples(300, seed=5)
    cache = FitCache(u, q, np.ones(len(u)))
    for scale in (0.02, 0.01, 0.015):
        rho = np.full(len(u), scale)

        def ratios(d, rho=rho):
            return violation_ratios(d, rho, ConstraintType.BOX)

        warm = paper_control_points(cache, ratios, str)
        cold = paper_control_points(FitCache(u, q, np.ones(len(u))), ratios, str)
        assert warm.n_control_points == cold.n_control_points
        np.testing.assert_allclose(warm.control_points, cold.control_points)


def test_infeasible_everywhere_names_the_worst_sample():
    """When no N fits (here: a duplicated parameter pulls two samples apart), the error names a sample."""
    u = np.array([0.0, 0.25, 0.5, 0.5, 0.75, 1.0])
    q = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0], [2, -1, 0], [3, 0, 0], [4, 0, 0]], float)
    rho = np.full(6, 0.1)
    cache = FitCache(u, q, np.ones(6))
    with pytest.raises(InfeasibleError, match=r"sample [23] \(rho 0.1\)"):
        paper_control_points(cache, lambda d: violation_ratios(d, rho, ConstraintType.BALL), lambda j: f"rho {rho[j]}")


def test_deadline_stops_the_search_with_a_clear_message():
    """An exhausted time budget raises BudgetExceededError saying how far the search got."""
    u, q = wavy_samples(400, seed=6)
    rho = np.full(len(u), 1e-9)
    cache = FitCache(u, q, np.ones(len(u)))
    with pytest.raises(BudgetExceededError, match="time budget"):
        paper_control_points(cache, lambda d: violation_ratios(d, rho, ConstraintType.BALL), str, deadline=0.0)
