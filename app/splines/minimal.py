"""The true minimum number of control points: the smallest N whose constrained problem is feasible.

Alg. 1 of paper 000 stops at the first N whose least-squares (lambda = 0) spline meets every
tolerance. That N is sufficient, not necessary: the constrained problem (eq. 10 with eq. 11-15)
is often feasible with a third of the control points or fewer, and its feasibility is not
monotone in N either, so no bisection is exact. This search decides every N below Alg. 1's, in
increasing order, and stops at the first feasible one:

- infeasible N are proven so by a checked Farkas certificate of the phase-1 LP
  (:func:`app.splines.solve.decide_feasibility`); the certificate's rows are implied by their
  samples' constraints at any N, so they are tried first at the next N, where the LP involves
  only the few control points those samples see (:func:`app.splines.solve.rows_phase_one`),
- the first feasible N is shown so by a spline meeting every sample, which is at the same time
  the constrained smoothing optimum at that N.

If every N below Alg. 1's is infeasible, Alg. 1's N is the minimum (its least-squares spline is
feasible).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from app.errors import BudgetExceededError
from app.splines.constraints import SampleConstraints
from app.splines.search import FitCache
from app.splines.solve import ConstrainedSolution, decide_feasibility, feasible_radius, rows_phase_one

__all__ = ["MinimalResult", "minimal_control_points"]

_KEPT_ROWS = 100  # certificate rows carried to the next N (more only make its LPs larger: measured)


@dataclass(frozen=True)
class MinimalResult:
    """Outcome of the minimal-N search.

    Attributes:
        n_control_points: N + 1, the smallest number of control points with a feasible
            constrained problem.
        solution: the constrained smoothing optimum at that N, or None when it is Alg. 1's N
            (then solve it as usual).
        n_decided: values of N decided (all infeasible but the last).
        n_certified_by_neighbour: of those, how many a neighbouring N's certificate settled.
        seconds: wall time of the search.
        solution_seconds: of which the decision of the feasible N (its constrained solve).
    """

    n_control_points: int
    solution: ConstrainedSolution | None
    n_decided: int
    n_certified_by_neighbour: int
    seconds: float
    solution_seconds: float = 0.0


def minimal_control_points(
    cache: FitCache,
    constraints: SampleConstraints,
    lam: float,
    n_control_points_paper: int,
    n_start: int = 3,
    deadline: float | None = None,
) -> MinimalResult:
    """The smallest N + 1 <= Alg. 1's for which some spline meets every sample's constraint.

    Args:
        cache: the least-squares fits of the samples (filled by Alg. 1's search).
        constraints: every sample's constraint.
        lam: lambda of the constrained smoothing problem solved at the answer.
        n_control_points_paper: Alg. 1's N + 1 (feasible by construction).
        n_start: the first N tried.
        deadline: time.perf_counter() value after which a BudgetExceededError is raised.
    """
    start = time.perf_counter()
    rows = None
    n_decided = n_cheap = 0
    dim = cache.points.shape[1]
    for n_cp in range(max(n_start, cache.degree) + 1, n_control_points_paper):
        if deadline is not None and time.perf_counter() > deadline:
            raise BudgetExceededError(
                f"the minimal-N search ran out of its time budget at N + 1 = {n_cp} (Alg. 1 needs "
                f"{n_control_points_paper}); raise the time budget or use control_points = paper"
            )
        n_decided += 1
        center = cache.approximating(n_cp)
        if rows is not None and center is not None:
            radius = feasible_radius(cache.smallest_eigenvalue(n_cp), cache.weights, constraints, dim)
            _, certificate = rows_phase_one(cache.u, cache.points, n_cp, rows, center, radius)
            if certificate is not None:
                n_cheap += 1
                rows = certificate
                continue
        began = time.perf_counter()
        decision = decide_feasibility(cache.problem(n_cp), lam, constraints, rows, deadline)
        if decision.feasible:
            now = time.perf_counter()
            return MinimalResult(n_cp, decision.solution, n_decided, n_cheap, now - start, now - began)
        rows = _merge(decision.rows, rows)
    return MinimalResult(n_control_points_paper, None, n_decided, n_cheap, time.perf_counter() - start)


def _merge(new, old):
    """The new certificate's rows, then as many of the previous ones as fit."""
    if old is None:
        return new
    room = max(0, _KEPT_ROWS - len(new[0]))
    return tuple(np.concatenate([a, b[:room]]) for a, b in zip(new, old, strict=True))
