"""The constrained smoothing spline: feasible at every sample, optimal by a second solver."""

import clarabel
import numpy as np
import pytest
import scipy.interpolate
import scipy.sparse as sp

from app.errors import InfeasibleError
from app.splines import (
    ConstraintType,
    FitCache,
    OptimizationConfig,
    SplineFitProblem,
    clamped_uniform_knots,
    cylinder_frames,
    paper_control_points,
    solve_constrained,
    tolerance_from_stiffness,
    violation_ratios,
)
from app.splines.constraints import SampleConstraints
from app.splines.minimal import minimal_control_points
from app.splines.solve import decide_feasibility, feasible_radius, smallest_normal_eigenvalue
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


@pytest.mark.parametrize("warm_ratios", [False, True], ids=["no-warm-ratios", "warm-ratios"])
@pytest.mark.parametrize("kind", list(ConstraintType))
def test_constrained_solution_matches_clarabel_and_holds_everywhere(kind, warm_ratios):
    """Every sample is within (1 + 1e-6) rho_j and Clarabel's objective agrees to 1e-6 relative, also
    when the solve is given the warm start's ratios (on this small fixture too many samples are near
    their tolerance to screen, so every ratio is evaluated: the 57,000-sample test below screens)."""
    u, q, rho = _fixture()
    frames = cylinder_frames(q) if kind is ConstraintType.CYLINDER else None
    cache = FitCache(u, q, np.ones(len(u)))
    search = paper_control_points(cache, lambda d: violation_ratios(d, rho, kind, frames), str)
    problem = cache.problem(search.n_control_points)
    warm = search.ratios if warm_ratios else None
    solution = solve_constrained(problem, LAM, rho, kind, frames, search.control_points, warm_ratios=warm)
    ratios = violation_ratios(problem.deviations(solution.control_points), rho, kind, frames)
    np.testing.assert_allclose(solution.ratios, ratios, rtol=1e-12, atol=1e-12)  # exact in the result
    assert ratios.max() <= 1 + 1e-6
    assert solution.optimal and solution.feasible
    # Constraints must really be active on this fixture, or the test proves nothing.
    unconstrained = problem.solve(LAM)
    assert violation_ratios(problem.deviations(unconstrained), rho, kind, frames).max() > 1.05
    reference = _clarabel_objective(u, q, rho, search.n_control_points, kind, frames, LAM)
    assert solution.objective == pytest.approx(reference, rel=1e-6)


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_screened_ratios_bound_the_true_ones_and_are_exact_where_they_matter(kind):
    """updated_ratios: never below the true ratio, and equal to it wherever the true one exceeds 0.95
    (there the working set needs it), for moves of the spline from tiny to large."""
    from app.splines.working_set import NEAR, WorkingSetQP

    u, q, rho = _fixture()
    frames = cylinder_frames(q) if kind is ConstraintType.CYLINDER else None
    # Tolerances loose enough that few samples are near them, so that the ratios are really screened.
    ball = kind is ConstraintType.BALL
    constraints = SampleConstraints(rho * (1.5 if ball else 1.0), kind, frames, 1.5 if frames is not None else 1.0)
    problem = SplineFitProblem(u, q, np.ones(len(u)), 30)
    qp = WorkingSetQP(problem, LAM, constraints)
    start = problem.solve(0.0)
    known = qp.ratios(start)
    rng = np.random.default_rng(3)
    exacts = []
    for scale in (1e-5, 1e-4, 1e-3, 5e-3):
        moved = start + scale * rng.normal(size=start.shape)
        moved[[0, -1]] = start[[0, -1]]
        screened, exact = qp.updated_ratios(moved, start, known)
        exacts.append(exact)
        truth = qp.ratios(moved)
        assert np.all(screened >= truth - 1e-12)
        near = truth > NEAR
        np.testing.assert_allclose(screened[near], truth[near], rtol=1e-12)
        if exact:
            np.testing.assert_allclose(screened, truth, rtol=1e-12)
        start, known = moved, screened  # bounds of bounds stay bounds
    assert not all(exacts), "every move fell back to exact ratios: nothing was screened"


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
    tight = paper_control_points(cache, lambda d: violation_ratios(d, rho / 2, kind, frames), str)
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
    search = paper_control_points(cache, lambda d: violation_ratios(d, 0.4 * rho, kind), str)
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
    search = paper_control_points(cache, lambda d: violation_ratios(d, per_axis, ConstraintType.BOX), str)
    problem = cache.problem(search.n_control_points)
    solution = solve_constrained(problem, LAM, per_axis, ConstraintType.BOX, None, search.control_points)
    dev = np.abs(problem.deviations(solution.control_points))
    assert np.all(dev <= per_axis * (1 + 1e-6))
    assert np.any(dev[:, 2] > 0.99 * per_axis[:, 2])  # the tight axis is active


def _clarabel_margin(u, q, rho, n_control_points, kind, frames, along=1.0, ball=None):
    """tau* = min over splines of max_j (ratio_j) - 1, by Clarabel's conic interior point (every sample a cone).

    The constrained problem at this N is feasible exactly when tau* <= 0. ball = (center, radius):
    also ||X - center||_F <= radius, center of shape (N - 1, 3) for the internal control points.
    """
    knots = clamped_uniform_knots(n_control_points)
    B = scipy.interpolate.BSpline.design_matrix(u, knots, 3).toarray()
    ni = n_control_points - 2
    BI = B[:, 1:-1]
    target = q - B[:, [0, -1]] @ q[[0, -1]]
    nx = 3 * ni + 1  # internal control points by axis, then tau
    rows, rhs, cones = [], [], []

    def scaled(direction, j, scale):
        r = np.zeros(nx)
        for c in range(3):
            r[c * ni : (c + 1) * ni] = direction[c] * BI[j] * scale
        return r, direction @ target[j] * scale

    tau = np.zeros(nx)
    tau[-1] = 1.0
    interior = range(1, len(u) - 1)
    if kind is not ConstraintType.BALL:  # |d^T e_j| / rho <= 1 + tau: box axes, cylinder axis
        for j in interior:
            directions = np.eye(3) if kind is ConstraintType.BOX else frames[0, j : j + 1]
            scale = 1 / rho[j] if kind is ConstraintType.BOX else 1 / (along * rho[j])
            for d in directions:
                r, t = scaled(d, j, scale)
                rows += [r - tau, -r - tau]
                rhs += [1 + t, 1 - t]
        cones.append(clarabel.NonnegativeConeT(len(rows)))
    if kind is not ConstraintType.BOX:  # ||P e_j|| / rho <= 1 + tau: ball, cylinder across
        for j in interior:
            rows.append(-tau)
            rhs.append(1.0)
            directions = np.eye(3) if kind is ConstraintType.BALL else frames[1:, j]
            for d in directions:
                r, t = scaled(d, j, 1 / rho[j])
                rows.append(r)
                rhs.append(t)
            cones.append(clarabel.SecondOrderConeT(1 + len(directions)))
    if ball is not None:
        center, radius = ball
        rows.append(np.zeros(nx))
        rhs.append(radius)
        for k in range(3 * ni):
            r = np.zeros(nx)
            r[k] = -1.0
            rows.append(r)
            rhs.append(-center.T.ravel()[k])
        cones.append(clarabel.SecondOrderConeT(1 + 3 * ni))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    P = sp.csc_matrix((nx, nx))
    solution = clarabel.DefaultSolver(P, tau, sp.csc_matrix(np.array(rows)), np.array(rhs), cones, settings).solve()
    return float(solution.x[-1])


@pytest.fixture(scope="module")
def flipping_course():
    """500 samples of the compact corner course (corners, pauses, jerks) whose feasibility flips between N."""
    from app.synthetic import corner_course

    d = corner_course(n_samples=500, duration=10.0, seed=3)  # the obstacle course's layout before the winding path
    u = (d.t - d.t[0]) / (d.t[-1] - d.t[0])
    return u, d.position, tolerance_from_stiffness(d.stiffness, 0.004, 0.02)


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_feasibility_decisions_match_clarabel_for_every_n(flipping_course, kind):
    """Every N is decided as Clarabel's margin says (feasible iff tau* <= 0), flips included, and the
    minimal search returns Clarabel's smallest feasible N."""
    u, q, rho = flipping_course
    frames = cylinder_frames(q) if kind is ConstraintType.CYLINDER else None
    constraints = SampleConstraints(rho, kind, frames)
    cache = FitCache(u, q, np.ones(len(u)))
    paper = paper_control_points(cache, constraints, str)
    margins = {n: _clarabel_margin(u, q, rho, n, kind, frames) for n in range(16, 31)}
    ours = {n: decide_feasibility(cache.problem(n), LAM, constraints) for n in margins}
    for n, margin in margins.items():
        if abs(margin) > 1e-6:  # a margin at rounding level could go either way
            assert ours[n].feasible == (margin <= 0), (n, margin)
        if ours[n].feasible:
            assert ours[n].solution.max_violation_ratio <= 1 + 1e-6
        else:
            assert ours[n].margin > 0 and len(ours[n].certificate) > 0
    if kind is ConstraintType.BOX:
        feasible = [margins[n] <= 0 for n in sorted(margins)]
        assert any(a and not b for a, b in zip(feasible, feasible[1:], strict=False)), "the fixture must flip back"
    smallest = min(n for n, m in margins.items() if m <= 0)
    assert all(_clarabel_margin(u, q, rho, n, kind, frames) > 0 for n in range(4, 16))
    minimal = minimal_control_points(cache, constraints, LAM, paper.n_control_points)
    assert minimal.n_control_points == smallest < paper.n_control_points


def test_an_infeasible_n_is_reported_as_infeasible_with_the_samples_to_blame(flipping_course):
    """solve_constrained at an N that cannot meet the tolerances raises InfeasibleError (not a solver failure)."""
    u, q, rho = flipping_course
    problem = SplineFitProblem(u, q, np.ones(len(u)), 12)
    assert _clarabel_margin(u, q, rho, 12, ConstraintType.BALL, None) > 0.01
    with pytest.raises(InfeasibleError, match="no spline with 12 control points meets every tolerance"):
        solve_constrained(problem, LAM, rho, ConstraintType.BALL)


def test_a_certificate_is_infeasible_on_its_own_by_clarabel(flipping_course):
    """A certificate's samples, with the radius that bounds every feasible spline, are infeasible for Clarabel;
    and that radius does bound a feasible spline (found at a feasible N)."""
    u, q, rho = flipping_course
    constraints = SampleConstraints(rho, ConstraintType.BOX)
    problem = SplineFitProblem(u, q, np.ones(len(u)), 14)
    decision = decide_feasibility(problem, LAM, constraints)
    assert not decision.feasible
    center = problem.solve(0.0)[1:-1]
    radius = feasible_radius(smallest_normal_eigenvalue(problem), problem.weights, constraints, 3)
    keep = np.union1d([0, len(u) - 1], decision.certificate)
    margin = _clarabel_margin(u[keep], q[keep], rho[keep], 14, ConstraintType.BOX, None, ball=(center, radius))
    assert margin > 0
    feasible_n = minimal_control_points(FitCache(u, q, np.ones(len(u))), constraints, LAM, 40).n_control_points
    at = SplineFitProblem(u, q, np.ones(len(u)), feasible_n)
    spline = decide_feasibility(at, LAM, constraints).solution.control_points
    bound = feasible_radius(smallest_normal_eigenvalue(at), at.weights, constraints, 3)
    assert np.linalg.norm(spline[1:-1] - at.solve(0.0)[1:-1]) <= bound


@pytest.mark.parametrize("along", [0.5, 3.0])
def test_cylinder_along_factor_scales_the_axial_limit_only(along):
    """With along = F the solution keeps |e_t| <= F rho and ||e_n|| <= rho, and matches Clarabel's objective."""
    u, q, rho = _fixture(seed=11)
    frames = cylinder_frames(q)
    constraints = SampleConstraints(rho, ConstraintType.CYLINDER, frames, along)
    cache = FitCache(u, q, np.ones(len(u)))
    search = paper_control_points(cache, constraints, str)
    problem = cache.problem(search.n_control_points)
    solution = solve_constrained(problem, LAM, constraints, warm_start=search.control_points)
    e = problem.deviations(solution.control_points)
    axial = np.abs(np.sum(e * frames[0], axis=1))
    radial = np.hypot(np.sum(e * frames[1], axis=1), np.sum(e * frames[2], axis=1))
    assert np.all(axial <= along * rho * (1 + 1e-6)) and np.all(radial <= rho * (1 + 1e-6))
    assert solution.feasible and solution.optimal


def test_a_polished_round_equals_piqp_on_the_same_rows(monkeypatch):
    """At the paper's size the cylinder's later rounds only refine a few cuts; the polish (one
    equality-constrained solve on the last active rows, KKT checked) must then give PIQP's optimum
    of the same working set, and the whole solve must stay within every tolerance."""
    from app.splines.working_set import WorkingSetQP
    from app.synthetic import obstacle_course

    d = obstacle_course(n_samples=57_000, duration=57.45, seed=0)
    u = (d.t - d.t[0]) / (d.t[-1] - d.t[0])
    rho = tolerance_from_stiffness(d.stiffness, 0.005, 0.025)
    constraints = SampleConstraints(rho, ConstraintType.CYLINDER, cylinder_frames(d.position))
    cache = FitCache(u, d.position, np.ones(len(u)))
    search = paper_control_points(cache, constraints, str)
    problem = cache.problem(search.n_control_points)
    qp = WorkingSetQP(problem, 1e-5, constraints)
    control_points = qp.unconstrained()
    ratios = qp.ratios(control_points)
    compared = 0
    for _ in range(6):
        qp.extend(control_points, ratios)
        polished = qp.polish(control_points)
        reference = qp.solve(control_points)  # PIQP on the same rows
        if polished is not None:
            compared += 1
            scale = np.abs(reference - problem.points.mean(axis=0)).max()
            np.testing.assert_allclose(polished, reference, rtol=0, atol=1e-7 * scale)
            assert problem.quadratic_cost(polished, 1e-5) == pytest.approx(
                problem.quadratic_cost(reference, 1e-5), rel=1e-9
            )
        control_points = reference
        ratios = qp.ratios(control_points)
        if ratios.max() <= 1 + 1e-7:
            break
    assert compared >= 1, "no round was polished: the test proves nothing"
    exact = []  # whether each update of the ratios evaluated every sample

    def spied(self, *args):
        ratios, all_evaluated = updated_ratios(self, *args)
        exact.append(all_evaluated)
        return ratios, all_evaluated

    updated_ratios = WorkingSetQP.updated_ratios
    monkeypatch.setattr(WorkingSetQP, "updated_ratios", spied)
    solution = solve_constrained(
        problem, 1e-5, constraints, warm_start=search.control_points, warm_ratios=search.ratios
    )
    assert exact and not all(exact), f"the screened solve never screened: {exact}"
    assert solution.max_violation_ratio <= 1 + 1e-6
    assert solution.objective == pytest.approx(problem.quadratic_cost(control_points, 1e-5), rel=1e-8)
