"""The constrained smoothing spline: feasible at every sample, optimal by a second solver."""

import clarabel
import numpy as np
import pytest
import scipy.interpolate
import scipy.sparse as sp

from app.splines import (
    ConstraintType,
    FitCache,
    OptimizationConfig,
    SplineFitProblem,
    clamped_uniform_knots,
    cylinder_frames,
    minimum_control_points,
    solve_constrained,
    violation_ratios,
)
from tests.conftest import wavy_samples

LAM = 1e-4


def _fixture(n=300, seed=7):
    u, q = wavy_samples(n, seed=seed, noise=4e-3)
    rng = np.random.default_rng(seed)
    rho = rng.uniform(0.004, 0.012, n)
    return u, q, rho


def _clarabel_objective(u, q, rho, n_control_points, kind, frames, lam):
    """The same problem with every sample a constraint, solved by Clarabel's conic interior point."""
    knots = clamped_uniform_knots(n_control_points)
    B = scipy.interpolate.BSpline.design_matrix(u, knots, 3).toarray()
    G = SplineFitProblem(u, q, np.ones(len(u)), n_control_points).gram
    ni = n_control_points - 2
    BI, BE = B[:, 1:-1], B[:, [0, -1]]
    PE = q[[0, -1]]
    target = q - BE @ PE
    M = BI.T @ BI + lam * G[1:-1, 1:-1]
    b = BI.T @ target - lam * G[1:-1][:, [0, -1]] @ PE
    P = sp.csc_matrix(np.kron(np.eye(3), 2 * M))
    qvec = -2 * b.T.ravel()
    rows, rhs, cones = [], [], []

    def row(direction, j):
        r = np.zeros(3 * ni)
        for c in range(3):
            r[c * ni : (c + 1) * ni] = direction[c] * BI[j]
        return r, direction @ target[j]

    interior = range(1, len(u) - 1)
    if kind is ConstraintType.BOX:
        for j in interior:
            for c in range(3):
                r, t = row(np.eye(3)[c], j)
                rows += [r, -r]
                rhs += [rho[j] + t, rho[j] - t]
        cones.append(clarabel.NonnegativeConeT(len(rows)))
    else:
        if kind is ConstraintType.CYLINDER:
            for j in interior:
                r, t = row(frames[0, j], j)
                rows += [r, -r]
                rhs += [rho[j] + t, rho[j] - t]
            cones.append(clarabel.NonnegativeConeT(len(rows)))
        axes = [np.eye(3)[c] for c in range(3)] if kind is ConstraintType.BALL else None
        for j in interior:
            rows.append(np.zeros(3 * ni))
            rhs.append(rho[j])
            directions = axes if axes is not None else [frames[1, j], frames[2, j]]
            for d in directions:
                r, t = row(d, j)
                rows.append(r)
                rhs.append(t)
            cones.append(clarabel.SecondOrderConeT(1 + len(directions)))
    A = sp.csc_matrix(np.array(rows))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
    solution = clarabel.DefaultSolver(sp.triu(P).tocsc(), qvec, A, np.array(rhs), cones, settings).solve()
    x = np.array(solution.x)
    control = np.zeros((n_control_points, 3))
    control[[0, -1]] = PE
    control[1:-1] = x.reshape(3, ni).T
    dev = B @ control - q
    return float(np.sum(dev * dev) + lam * np.einsum("ad,ab,bd->", control, G, control))


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_constrained_solution_matches_clarabel_and_holds_everywhere(kind):
    """Every sample is within (1 + 1e-6) rho_j and Clarabel's objective agrees to 1e-6 relative."""
    u, q, rho = _fixture()
    frames = cylinder_frames(q) if kind is ConstraintType.CYLINDER else None
    cache = FitCache(u, q, np.ones(len(u)))
    search = minimum_control_points(cache, lambda d: violation_ratios(d, rho, kind, frames), str)
    problem = cache.problem(search.n_control_points)
    solution = solve_constrained(problem, LAM, rho, kind, frames, search.control_points)
    ratios = violation_ratios(problem.deviations(solution.control_points), rho, kind, frames)
    assert ratios.max() <= 1 + 1e-6
    assert solution.optimal and solution.feasible
    # Constraints must really be active on this fixture, or the test proves nothing.
    unconstrained = problem.solve(LAM)
    assert violation_ratios(problem.deviations(unconstrained), rho, kind, frames).max() > 1.05
    reference = _clarabel_objective(u, q, rho, search.n_control_points, kind, frames, LAM)
    assert solution.objective == pytest.approx(reference, rel=1e-6)


def _solve_at(problem, rho, kind, frames, lam=LAM):
    return solve_constrained(problem, lam, rho, kind, frames, problem.solve(0.0))


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_table_iii_orderings(kind, course_demo):
    """J1 rises and J2 falls from lambda = 0 through rho*/2, rho*, 2 rho* to unconstrained smoothing.

    The paper's regime: lambda large enough that the unconstrained smoothing spline leaves even
    the 2 rho* tube, so the tube is active at every level. All splines share the N of rho*/2.
    """
    lam = 3e-3
    u, q = course_demo.u, course_demo.position
    rho = course_demo.position_tolerance(OptimizationConfig())
    frames = cylinder_frames(q) if kind is ConstraintType.CYLINDER else None
    cache = FitCache(u, q, np.ones(len(u)))
    tight = minimum_control_points(cache, lambda d: violation_ratios(d, rho / 2, kind, frames), str)
    problem = cache.problem(tight.n_control_points)
    splines = [problem.solve(0.0)]
    splines += [_solve_at(problem, scale * rho, kind, frames, lam).control_points for scale in (0.5, 1.0, 2.0)]
    splines.append(problem.solve(lam))
    j1 = [problem.approximation_error(P) for P in splines]
    j2 = [problem.roughness(P) for P in splines]
    assert all(a < b for a, b in zip(j1, j1[1:], strict=False)), j1
    assert all(a > b for a, b in zip(j2, j2[1:], strict=False)), j2


def test_tightening_tolerances_never_lowers_roughness():
    """Scaling every rho_j down never lowers J2 (the admissible sets are nested around the samples)."""
    u, q, rho = _fixture(seed=9)
    cache = FitCache(u, q, np.ones(len(u)))
    kind = ConstraintType.BALL
    search = minimum_control_points(cache, lambda d: violation_ratios(d, 0.4 * rho, kind), str)
    problem = cache.problem(search.n_control_points)
    j2 = [
        problem.roughness(_solve_at(problem, s * rho, kind, None).control_points)
        for s in (0.4, 0.6, 0.8, 1.0, 1.5, 3.0)
    ]
    assert all(a >= b * (1 - 1e-9) for a, b in zip(j2, j2[1:], strict=False)), j2


def test_very_large_tolerance_gives_the_unconstrained_smoothing_spline():
    """With rho far above every deviation the constrained solution is the closed-form smoothing spline."""
    u, q, rho = _fixture()
    problem = SplineFitProblem(u, q, np.ones(len(u)), 12)
    solution = _solve_at(problem, np.full(len(u), 10.0), ConstraintType.BOX, None)
    np.testing.assert_allclose(solution.control_points, problem.solve(LAM), atol=1e-12)
    assert solution.optimal and solution.rounds == 0


def test_per_axis_box_tolerances_are_respected():
    """A box with a different rho per axis keeps each axis inside its own bound."""
    u, q, rho = _fixture(seed=10)
    per_axis = np.c_[rho, 2 * rho, 0.5 * rho]
    cache = FitCache(u, q, np.ones(len(u)))
    search = minimum_control_points(cache, lambda d: violation_ratios(d, per_axis, ConstraintType.BOX), str)
    problem = cache.problem(search.n_control_points)
    solution = solve_constrained(problem, LAM, per_axis, ConstraintType.BOX, None, search.control_points)
    dev = np.abs(problem.deviations(solution.control_points))
    assert np.all(dev <= per_axis * (1 + 1e-6))
    assert np.any(dev[:, 2] > 0.99 * per_axis[:, 2])  # the tight axis is active
