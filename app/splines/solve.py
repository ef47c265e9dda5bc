"""The second stage of paper 000 Alg. 1: the constrained smoothing spline, solved with CasADi.

minimize J1 + lambda J2 over the internal control points, subject to every sample's box, ball or
cylinder constraint (eq. 11-15). With n >> N most constraints are slack, so the problem is solved
on a working set: only the samples whose current fit comes near their tolerance are constrained,
the result is checked at every sample, and violated samples are added until none is left. The
optimum of a relaxation that is feasible for the full problem is the full problem's optimum.

Each working-set problem (app.splines.working_set) is a sparse convex QP solved by PIQP through CasADi's ``conic``
interface. Ball and (the radial part of) cylinder constraints are convex but curved; they enter
the QP as outer slabs |d^T e| <= rho whose direction d is refined at every round at the samples
that still violate (supporting hyperplanes), which converges to the curved constraint. Rows are
scaled by 1 / rho_j so that the solver's absolute tolerance is a tolerance on the violation ratio.

Whether an N admits any spline at all is decided by :func:`decide_feasibility`: a phase-1 LP on
the working set (app.splines.phase_one) proves infeasibility with a checked Farkas certificate, or
the constrained QP ends at a spline that meets every sample. solve_constrained uses the same LP when
a QP fails (an interior-point method on an infeasible QP runs to its iteration limit rather than
saying so), and then reports the N as infeasible.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from app.errors import BudgetExceededError, InfeasibleError, SolverError
from app.splines.constraints import ConstraintType, SampleConstraints
from app.splines.phase_one import feasible_radius, rows_phase_one, smallest_normal_eigenvalue
from app.splines.smoothing import SplineFitProblem
from app.splines.working_set import CONVERGED, NEAR, QPFailedSignal, WorkingSetQP

__all__ = [
    "ConstrainedSolution",
    "FeasibilityDecision",
    "decide_feasibility",
    "feasible_radius",
    "rows_phase_one",
    "smallest_normal_eigenvalue",
    "solve_constrained",
]

FEASIBILITY_TOLERANCE = 1e-6  # the contract: every sample within (1 + 1e-6) rho_j
_NEARLY = 1.05  # a QP spline this close to feasible: skip the next round's LP (it runs if the QP fails)
SOLVER_NAME = "casadi/piqp (working set)"


@dataclass(frozen=True)
class ConstrainedSolution:
    """Result of the constrained smoothing problem.

    Attributes:
        control_points: Shape (N + 1, d), the optimal control points.
        objective: J = J1 + lambda J2 at the solution.
        max_violation_ratio: max over samples of deviation / rho_j (<= 1 + 1e-6 when feasible).
        optimal: True when the working set converged (objective == optimum to solver accuracy).
        rounds: working-set rounds (QP solves).
        working_set_size: samples constrained in the last QP.
        status: a short human-readable account of how the solve ended.
        solver: name of the numerical solver.
        ratios: Shape (n + 1,), the violation ratio of every sample at the solution, or None.
    """

    control_points: np.ndarray
    objective: float
    max_violation_ratio: float
    optimal: bool
    rounds: int
    working_set_size: int
    status: str
    solver: str = SOLVER_NAME
    ratios: np.ndarray | None = None

    @property
    def feasible(self) -> bool:
        """Every sample is inside its tolerance to within the contract's 1e-6."""
        return self.max_violation_ratio <= 1.0 + FEASIBILITY_TOLERANCE


@dataclass(frozen=True)
class FeasibilityDecision:
    """Whether the constrained problem at one N has any solution, and the proof.

    Attributes:
        feasible: some spline with these N + 1 control points meets every sample's constraint.
        solution: when feasible, the constrained smoothing optimum at this N (as solve_constrained).
        certificate: when infeasible, the samples whose rows carry the Farkas certificate.
        rows: when infeasible, those rows (samples, directions, scales), valid at any N.
        margin: when infeasible, tau* > 0 of the phase-1 LP: no spline comes closer than a ratio
            of 1 + tau* on the certificate's rows.
        rounds: LP and QP solves used.
    """

    feasible: bool
    solution: ConstrainedSolution | None
    certificate: np.ndarray
    rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    margin: float
    rounds: int


class _InfeasibleSignal(Exception):  # noqa: N818 (control flow, never raised to callers)
    def __init__(self, margin: float, samples: np.ndarray, rounds: int) -> None:
        super().__init__(margin)
        self.margin, self.samples, self.rounds = margin, samples, rounds


def solve_constrained(
    problem: SplineFitProblem,
    lam: float,
    tolerance: np.ndarray | SampleConstraints,
    kind: ConstraintType | None = None,
    frames: np.ndarray | None = None,
    warm_start: np.ndarray | None = None,
    deadline: float | None = None,
    max_rounds: int = 60,
    along: float = 1.0,
    warm_ratios: np.ndarray | None = None,
) -> ConstrainedSolution:
    """The constrained smoothing B-spline at a fixed number of control points.

    Args:
        problem: the fit data at the chosen N.
        lam: lambda >= 0.
        tolerance: Shape (n + 1,), or (n + 1, d) per axis for the box: rho_j > 0; or the
            samples' constraints whole (then kind, frames and along are taken from it).
        kind: box, ball or cylinder.
        frames: Shape (3, n + 1, 3), cylinder frames (cylinder only).
        warm_start: Shape (N + 1, d), a feasible spline (the approximating spline of the search);
            the fallback should the working set not converge.
        deadline: time.perf_counter() value after which the solve stops.
        max_rounds: the largest number of working-set rounds.
        along: the cylinder's along-path half-length as a factor of rho_j (eq. 14).
        warm_ratios: Shape (n + 1,), the warm start's violation ratios (or upper bounds of them), if
            known: then the samples far inside their tolerance are not evaluated again (see
            ``updated_ratios``).

    Raises:
        InfeasibleError: no spline with these N + 1 control points meets every constraint (proven
            by a checked Farkas certificate).
        SolverError: the QP solver failed.
        BudgetExceededError: the deadline passed before any usable solution.
    """
    constraints = _constraints(tolerance, kind, frames, along)
    qp = WorkingSetQP(problem, lam, constraints)
    try:
        return _working_set_solve(qp, problem, lam, warm_start, deadline, max_rounds, warm_ratios)
    except _InfeasibleSignal as proof:
        worst = ", ".join(str(int(j)) for j in proof.samples[:5])
        raise InfeasibleError(
            f"no spline with {problem.n_control_points} control points meets every tolerance: the solver's "
            f"certificate shows that samples {worst}{'...' if len(proof.samples) > 5 else ''} cannot all be met "
            f"(the best reaches {1 + proof.margin:.4g}x their tolerance); use more control points or wider tolerances"
        ) from None


def decide_feasibility(
    problem: SplineFitProblem,
    lam: float,
    constraints: SampleConstraints,
    prior_rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    deadline: float | None = None,
    max_new: int | None = None,
    max_rounds: int = 200,
) -> FeasibilityDecision:
    """Decide exactly whether any spline with these N + 1 control points meets every constraint.

    Each round first runs the phase-1 LP on the working set (the least-squares fit's worst
    samples, plus ``prior_rows``, e.g. the certificate of a neighbouring N): tau* > 0 with a
    checked certificate proves the N infeasible. Otherwise the constrained smoothing QP on the
    working set gives a spline; if it meets every sample, the N is feasible and that spline is the
    constrained optimum at this N; else its violated samples join the working set.

    Args:
        problem: the fit data at this N.
        lam: lambda of the smoothing objective (the solution's, when feasible).
        constraints: every sample's constraint.
        prior_rows: rows implied by the samples' constraints to include from the start.
        deadline: time.perf_counter() value after which a BudgetExceededError is raised.
        max_new: the most samples added to the working set per round (default 2 (N + 1), >= 64).
        max_rounds: the most rounds.

    Raises:
        SolverError: a solver failed, or the rounds ran out undecided.
        BudgetExceededError: the deadline passed undecided.
    """
    qp = WorkingSetQP(problem, lam, constraints)
    control_points = qp.unconstrained()
    ratios = qp.ratios(control_points)
    if ratios.max() <= 1.0:
        solution = _no_active_solution(problem, lam, control_points, ratios)
        return FeasibilityDecision(True, solution, np.zeros(0, int), None, 0.0, 0)
    cap = max_new if max_new is not None else max(64, 2 * problem.n_control_points)
    qp.extend(control_points, ratios, cap=cap)
    qp.add_rows(prior_rows)
    solves = 0
    previous = control_points  # the spline whose ratios are known
    near = False  # the last QP solution was within _NEARLY of feasible
    for rounds in range(1, max_rounds + 1):
        # The LP first: an infeasible working set is proven so at once, and the QP, which an
        # infeasible QP would run to its iteration limit, only sees rows the LP found feasible. Once
        # the QP's spline is nearly feasible the N most likely is, and the LP runs only if the QP fails.
        failed = None
        if near:
            try:
                control_points = qp.solve(control_points)
            except QPFailedSignal as failure:
                failed = failure
        if not near or failed is not None:
            margin, certificate = qp.phase_one(*qp.center_and_radius())
            solves += 1
            if certificate is not None:
                return FeasibilityDecision(False, None, np.unique(certificate[0]), certificate, margin, solves)
            try:
                control_points = qp.solve(control_points)
            except QPFailedSignal as failure:
                raise SolverError(
                    f"the QP solver stopped with status {failure.status!r} on {failure.rows} rows at "
                    f"N + 1 = {problem.n_control_points}, although the phase-1 LP finds those rows feasible"
                ) from None
        solves += 1
        ratios, exact = qp.updated_ratios(control_points, previous, ratios)
        previous = control_points
        near = ratios.max() <= _NEARLY
        if ratios.max() <= 1.0 + CONVERGED:
            if not exact:
                ratios = qp.ratios(control_points)  # exact at every sample, for the result
            objective = problem.quadratic_cost(control_points, lam)
            solution = ConstrainedSolution(
                control_points, objective, float(ratios.max()), True, rounds,
                qp.n_samples_constrained, f"optimal after {rounds} working-set rounds", ratios=ratios,
            )  # fmt: skip
            return FeasibilityDecision(True, solution, np.zeros(0, int), None, 0.0, solves)
        if deadline is not None and time.perf_counter() > deadline:
            raise BudgetExceededError(
                f"deciding whether {problem.n_control_points} control points can meet every tolerance ran out "
                "of the time budget; raise the time budget or use control_points = paper"
            )
        cap *= 2  # few rows while a certificate is likely, then quickly all the active samples
        qp.extend(control_points, ratios, cap=cap)
    raise SolverError(
        f"deciding whether {problem.n_control_points} control points can meet every tolerance took more "
        f"than {max_rounds} rounds"
    )


def _constraints(tolerance, kind, frames, along) -> SampleConstraints:
    if isinstance(tolerance, SampleConstraints):
        return tolerance
    if kind is None:
        raise SolverError("solve_constrained needs the constraint type with a tolerance array")
    return SampleConstraints(np.asarray(tolerance, dtype=float), kind, frames, along)


def _no_active_solution(problem, lam, control_points, ratios) -> ConstrainedSolution:
    return ConstrainedSolution(
        control_points,
        problem.quadratic_cost(control_points, lam),
        float(ratios.max()),
        True,
        0,
        0,
        "no constraint is active: the unconstrained smoothing spline is inside every tolerance",
        ratios=ratios,
    )


def _working_set_solve(qp, problem, lam, warm_start, deadline, max_rounds, warm_ratios=None) -> ConstrainedSolution:
    control_points = qp.unconstrained()
    if warm_start is not None and warm_ratios is not None and warm_ratios.max() > NEAR:
        # (a warm start well inside every tolerance most likely leaves no constraint active, and then
        # every ratio is needed exactly at once)
        ratios, exact = qp.updated_ratios(control_points, warm_start, warm_ratios)
    else:
        ratios, exact = qp.ratios(control_points), True
    if ratios.max() <= 1.0:
        return _no_active_solution(problem, lam, control_points, ratios if exact else qp.ratios(control_points))
    rounds = 0
    converged = False
    polishing = True  # until a polish fails: then the active set moves too much for it, PIQP for the rest
    while rounds < max_rounds:
        if deadline is not None and time.perf_counter() > deadline:
            break
        qp.extend(control_points, ratios)
        previous = control_points
        try:
            polished = qp.polish(control_points) if rounds and polishing else None
            polishing = polishing and (polished is not None or not rounds)
            control_points = polished if polished is not None else qp.solve(control_points)
        except QPFailedSignal as failure:
            margin, certificate = qp.phase_one(*qp.center_and_radius())
            if certificate is not None:
                raise _InfeasibleSignal(margin, np.unique(certificate[0]), rounds + 1) from None
            raise SolverError(
                f"the QP solver stopped with status {failure.status!r} on {failure.rows} rows, "
                "although the phase-1 LP finds those rows feasible"
            ) from None
        rounds += 1
        ratios, exact = qp.updated_ratios(control_points, previous, ratios)
        if ratios.max() <= 1.0 + CONVERGED:
            converged = True
            break
    if not exact:
        ratios = qp.ratios(control_points)  # exact at every sample, for the result
    status = f"optimal after {rounds} working-set rounds" if converged else ""
    if not converged or ratios.max() > 1.0 + FEASIBILITY_TOLERANCE:
        if warm_start is None or qp.ratios(warm_start).max() > 1.0:
            if deadline is not None and time.perf_counter() > deadline:
                raise BudgetExceededError(
                    f"the constrained solve ran out of its time budget after {rounds} rounds "
                    f"(worst violation {ratios.max():.3g}x) and has no feasible fallback"
                )
            raise SolverError(
                f"the working set did not converge in {rounds} rounds (worst violation "
                f"{ratios.max():.3g}x) and no feasible warm start was given"
            )
        control_points = _blend_into_feasible(qp, control_points, warm_start)
        ratios = qp.ratios(control_points)
        reason = "ran out of its time budget" if rounds < max_rounds else f"stopped after {rounds} rounds"
        status = f"the working set {reason}; blended toward the feasible warm start"
    objective = problem.quadratic_cost(control_points, lam)
    return ConstrainedSolution(
        control_points,
        objective,
        float(ratios.max()),
        converged,
        rounds,
        qp.n_samples_constrained,
        status,
        ratios=ratios,
    )


def _blend_into_feasible(qp: WorkingSetQP, candidate: np.ndarray, feasible: np.ndarray) -> np.ndarray:
    """The point nearest to candidate on the segment to a feasible point that is feasible.

    Each ratio is a convex function of the control points, so the segment's feasible part is an
    interval ending at the feasible point; bisection finds its other end.
    """
    low, high = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        if qp.ratios(candidate + mid * (feasible - candidate)).max() <= 1.0:
            high = mid
        else:
            low = mid
    return candidate + high * (feasible - candidate)
