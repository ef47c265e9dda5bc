"""The second stage of paper 000 Alg. 1: the constrained smoothing spline, solved with CasADi.

minimize J1 + lambda J2 over the internal control points, subject to every sample's box, ball or
cylinder constraint (eq. 11-15). With n >> N most constraints are slack, so the problem is solved
on a working set: only the samples whose current fit comes near their tolerance are constrained,
the result is checked at every sample, and violated samples are added until none is left. The
optimum of a relaxation that is feasible for the full problem is the full problem's optimum.

Each working-set problem is a sparse convex QP solved by PIQP through CasADi's ``conic``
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

import functools
import time
from dataclasses import dataclass

import casadi
import numpy as np
import scipy.linalg
import scipy.sparse as sp

from app.errors import BudgetExceededError, InfeasibleError, SolverError
from app.splines.constraints import ConstraintType, SampleConstraints
from app.splines.phase_one import (
    _constraint_matrix,
    _to_casadi,
    feasible_radius,
    phase_one,
    rows_phase_one,
    smallest_normal_eigenvalue,
)
from app.splines.smoothing import SplineFitProblem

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
_SHRINK = 1e-8  # the QP aims slightly inside the tolerance, so rounding never leaves it
_CONVERGED = 1e-7  # a relaxation this close to feasible is accepted as the optimum
_NEARLY = 1.05  # a QP spline this close to feasible: skip the next round's LP (it runs if the QP fails)
_NEAR = 0.95  # samples above this ratio join the working set before they are violated
_ROUNDING = 1e-9  # added to every move in updated_ratios (units of the samples), for rounding
_POLISH_ROWS = 600  # the most active rows of a polish: a dense m x m factorization a step (~10 ms at 600)
_POLISH_STEPS = 12  # active-set corrections a polish tries before PIQP takes over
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
    qp = _WorkingSetQP(problem, lam, constraints)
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
    qp = _WorkingSetQP(problem, lam, constraints)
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
            except _QPFailedSignal as failure:
                failed = failure
        if not near or failed is not None:
            margin, certificate = qp.phase_one(*qp.center_and_radius())
            solves += 1
            if certificate is not None:
                return FeasibilityDecision(False, None, np.unique(certificate[0]), certificate, margin, solves)
            try:
                control_points = qp.solve(control_points)
            except _QPFailedSignal as failure:
                raise SolverError(
                    f"the QP solver stopped with status {failure.status!r} on {failure.rows} rows at "
                    f"N + 1 = {problem.n_control_points}, although the phase-1 LP finds those rows feasible"
                ) from None
        solves += 1
        ratios, exact = qp.updated_ratios(control_points, previous, ratios)
        previous = control_points
        near = ratios.max() <= _NEARLY
        if ratios.max() <= 1.0 + _CONVERGED:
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
    if warm_start is not None and warm_ratios is not None and warm_ratios.max() > _NEAR:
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
        except _QPFailedSignal as failure:
            margin, certificate = qp.phase_one(*qp.center_and_radius())
            if certificate is not None:
                raise _InfeasibleSignal(margin, np.unique(certificate[0]), rounds + 1) from None
            raise SolverError(
                f"the QP solver stopped with status {failure.status!r} on {failure.rows} rows, "
                "although the phase-1 LP finds those rows feasible"
            ) from None
        rounds += 1
        ratios, exact = qp.updated_ratios(control_points, previous, ratios)
        if ratios.max() <= 1.0 + _CONVERGED:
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


class _QPFailedSignal(Exception):  # noqa: N818 (control flow, never raised to callers)
    def __init__(self, status: str, rows: int) -> None:
        super().__init__(status)
        self.status, self.rows = status, rows


def _blend_into_feasible(qp: _WorkingSetQP, candidate: np.ndarray, feasible: np.ndarray) -> np.ndarray:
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


class _WorkingSetQP:
    """The growing QP: objective fixed, rows added per constrained sample and cut direction."""

    def __init__(self, problem: SplineFitProblem, lam: float, constraints: SampleConstraints) -> None:
        self.problem, self.constraints = problem, constraints
        self.kind, self.frames = constraints.kind, constraints.frames
        self.tolerance = constraints.tolerance
        self.dim = problem.points.shape[1]
        self.n_interior = problem.n_control_points - 2
        self.band, self.rhs = problem.interior_system(lam)
        # q_j minus the fixed end control points' share of s(u_j): e_j = B_I,j X - target_j. Only the
        # samples of the first and last spans see the end control points.
        self.interior_samples = np.arange(1, problem.points.shape[0] - 1)
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (samples, directions, scales)
        self._constrained = np.zeros(problem.points.shape[0], dtype=bool)
        self._lam = float(lam)
        self._center: tuple[np.ndarray, float] | None = None
        self._gradient = -2.0 * self.rhs.T.ravel()
        self._multipliers: np.ndarray | None = None  # of the rows, by the last solve (> 0: upper bound)
        self._built: tuple | None = None  # (row blocks, matrix, offsets, samples) of _matrix
        self._unconstrained: np.ndarray | None = None

    @property
    def _hessian(self) -> tuple[casadi.DM, casadi.Sparsity]:
        key = ("qp_hessian", self._lam)
        if key not in self.problem.memo:  # built once per N and lambda, reused by every re-run
            hessian = _to_casadi(sp.block_diag([2.0 * _dense_band_to_sparse(self.band)] * self.dim, format="csc"))
            self.problem.memo[key] = (hessian, hessian.sparsity())
        return self.problem.memo[key]

    @property
    def n_samples_constrained(self) -> int:
        return int(self._constrained.sum())

    def unconstrained(self) -> np.ndarray:
        if self._unconstrained is None:
            try:
                interior = scipy.linalg.solveh_banded(self.band, self.rhs, check_finite=False)
            except np.linalg.LinAlgError:  # lambda = 0 and a basis function without samples: any minimizer
                dense = _dense_band_to_sparse(self.band).toarray()
                interior = np.linalg.lstsq(dense, self.rhs, rcond=None)[0]
            self._unconstrained = self._full(interior)
        return self._unconstrained.copy()

    def ratios(self, control_points: np.ndarray) -> np.ndarray:
        r = self.constraints.ratios(self.problem.deviations(control_points))
        r[[0, -1]] = 0.0  # interpolated exactly by construction
        return r

    def updated_ratios(
        self, control_points: np.ndarray, previous: np.ndarray, previous_ratios: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """(Ratios exact wherever they may exceed _NEAR and upper bounds below it elsewhere; whether all
        are exact).

        The basis is non-negative and sums to one, so a sample's deviation moves by at most the
        largest move of its span's p + 1 control points, and its ratio by at most that times
        ``_lipschitz``. Only the samples whose bound exceeds _NEAR are evaluated again: the rest can
        neither be violated nor join the working set (extend takes ratios above _NEAR), so the
        rounds are the same as with exact ratios everywhere, at a fraction of the cost.

        Args:
            control_points: Shape (N + 1, d), the new spline.
            previous: Shape (N + 1, d), a spline whose ratios (or upper bounds) are known.
            previous_ratios: Shape (n + 1,), those ratios, or upper bounds of them.
        """
        p = self.problem.degree
        move = np.sqrt(np.sum((control_points - previous) ** 2, axis=1))
        span_move = np.lib.stride_tricks.sliding_window_view(move, p + 1).max(axis=1) + _ROUNDING
        bound = span_move[self._first_control_point]
        bound *= self._lipschitz
        bound += previous_ratios
        uncertain = np.flatnonzero(bound > _NEAR)
        if len(uncertain) > bound.shape[0] // 4:
            return self.ratios(control_points), True
        dev = self.problem.evaluate_at(uncertain, control_points) - self.problem.points[uncertain]
        bound[uncertain] = self.constraints.ratios(dev, uncertain)
        bound[[0, -1]] = 0.0
        return bound, False

    @functools.cached_property
    def _first_control_point(self) -> np.ndarray:
        """Shape (n + 1,): the first of the p + 1 control points each sample's span sees."""
        return self.problem.spans - self.problem.degree

    @functools.cached_property
    def _lipschitz(self) -> np.ndarray:
        """Shape (n + 1,): the largest change of sample j's ratio per unit change of its deviation."""
        rho = self.tolerance if self.tolerance.ndim == 1 else self.tolerance.min(axis=1)
        factor = max(1.0, 1.0 / self.constraints.along) if self.kind is ConstraintType.CYLINDER else 1.0
        return factor / rho

    def extend(
        self, control_points: np.ndarray, ratios: np.ndarray, cap: int | None = None, extra: np.ndarray | None = None
    ) -> None:
        """Constrain the samples near or over their tolerance; refine cuts where still violated.

        Args:
            control_points: Shape (N + 1, d), the current spline.
            ratios: Shape (n + 1,), its violation ratios.
            cap: the most new samples to add (the worst first), None for all near ones.
            extra: Shape (k,), samples to constrain as well (e.g. a neighbouring N's certificate).
        """
        candidates = self.interior_samples[ratios[self.interior_samples] > _NEAR]
        new = candidates[~self._constrained[candidates]]
        if cap is not None and len(new) > cap:
            new = self._spread(new, ratios, cap)
        if extra is not None and len(extra):
            extra = np.asarray(extra, dtype=int)
            extra = extra[(extra > 0) & (extra < len(ratios) - 1)]
            new = np.union1d(new, extra[~self._constrained[extra]])
        if self.kind is ConstraintType.BOX:
            if len(new):
                self._add_box(new)
        else:
            violated = candidates[self._constrained[candidates] & (ratios[candidates] > 1.0 + _CONVERGED)]
            if self.kind is ConstraintType.CYLINDER and len(new):
                self._add_rows(new, self.frames[0, new], 1.0 / (self.constraints.along * self._rho(new)))
            cut = np.concatenate([new, violated])
            if len(cut):
                self._add_rows(cut, self._cut_directions(control_points, cut), 1.0 / self._rho(cut))
        self._constrained[new] = True

    def _spread(self, samples: np.ndarray, ratios: np.ndarray, cap: int) -> np.ndarray:
        """At most cap of the samples: the worst of every knot span first, then the worst overall.

        Infeasibility is local (a few spans that cannot bend enough), so a working set spread over
        the spans finds a certificate in fewer rounds than one crowded where the fit is worst.
        """
        spans = self.problem.spans[samples]  # sorted with the samples
        starts = np.flatnonzero(np.r_[True, spans[1:] != spans[:-1]])
        r = ratios[samples]
        order = np.lexsort((-r, spans))  # by span, worst first within each
        per_span = samples[order[starts]] if len(starts) <= cap else samples[order[starts]][:0]
        if len(per_span) == 0 or len(per_span) > cap:
            return samples[np.argpartition(r, len(r) - cap)[len(r) - cap :]]
        rest = np.setdiff1d(samples, per_span, assume_unique=True)
        room = cap - len(per_span)
        if room > 0 and len(rest):
            room = min(room, len(rest))
            rest = rest[np.argpartition(ratios[rest], len(rest) - room)[len(rest) - room :]]
            return np.union1d(per_span, rest)
        return per_span

    def _rho(self, samples: np.ndarray) -> np.ndarray:
        return self.tolerance[samples] if self.tolerance.ndim == 1 else self.tolerance[samples, 0]

    def _add_box(self, samples: np.ndarray) -> None:
        rho = (
            self.tolerance[samples]
            if self.tolerance.ndim == 2
            else np.repeat(self.tolerance[samples, None], self.dim, 1)
        )
        for axis in range(self.dim):
            directions = np.zeros((len(samples), self.dim))
            directions[:, axis] = 1.0
            self._add_rows(samples, directions, 1.0 / rho[:, axis])

    def _cut_directions(self, control_points: np.ndarray, samples: np.ndarray) -> np.ndarray:
        dev = self.problem.evaluate_at(samples, control_points) - self.problem.points[samples]
        if self.kind is ConstraintType.CYLINDER:
            tangent = self.frames[0, samples]
            dev = dev - np.sum(dev * tangent, axis=1, keepdims=True) * tangent  # across the tangent
        norms = np.linalg.norm(dev, axis=1, keepdims=True)
        fallback = (
            self.frames[1, samples] if self.kind is ConstraintType.CYLINDER else np.eye(self.dim)[[0] * len(samples)]
        )
        return np.where(norms > 0, dev / np.where(norms > 0, norms, 1.0), fallback)

    def _add_rows(self, samples: np.ndarray, directions: np.ndarray, scales: np.ndarray) -> None:
        self._rows.append((samples, directions, scales))

    def _matrix(self) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
        """The scaled rows: (A, shape (m, d (N - 1)); offsets c, shape (m,); row index, shape (m,))."""
        blocks = len(self._rows)
        if self._built is not None and self._built[0] == blocks:
            return self._built[1:]
        done = 0 if self._built is None else self._built[0]
        samples, directions, scales = (np.concatenate([r[k] for r in self._rows[done:]]) for k in range(3))
        matrix, offset = _constraint_matrix(
            self.problem.spans[samples], self.problem.basis_t[:, samples], self._target(samples),
            directions, scales, self.n_interior, self.problem.degree,
        )  # fmt: skip
        if done:  # the rows of earlier rounds are kept built
            _, old_matrix, old_offset, old_samples = self._built
            matrix = sp.vstack([old_matrix, matrix], format="csr")
            offset, samples = np.r_[old_offset, offset], np.r_[old_samples, samples]
        self._built = (blocks, matrix, offset, samples)
        return matrix, offset, samples

    def _target(self, samples: np.ndarray) -> np.ndarray:
        """q_j minus the fixed end control points' share of s(u_j), so that e_j = B_I,j X - target_j
        (only the samples of the first and last spans see the end control points)."""
        p, problem = self.problem.degree, self.problem
        spans = problem.spans[samples]
        target = problem.points[samples].copy()
        first, last = spans - p == 0, spans == problem.n_control_points - 1
        target[first] -= problem.basis_t[0, samples[first], None] * problem.points[0]
        target[last] -= problem.basis_t[p, samples[last], None] * problem.points[-1]
        return target

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every row so far: (samples, shape (m,); directions, shape (m, d); scales 1 / tolerance, shape (m,))."""
        return tuple(np.concatenate([r[k] for r in self._rows]) for k in range(3))

    def add_rows(self, rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> None:
        """Add rows known to be implied by their samples' constraints (e.g. a neighbouring N's certificate)."""
        if rows is not None and len(rows[0]):
            keep = (rows[0] > 0) & (rows[0] < self.problem.points.shape[0] - 1)
            self._rows.append(tuple(r[keep] for r in rows))

    def solve(self, start: np.ndarray, options: dict | None = None) -> np.ndarray:
        matrix, offset, _ = self._matrix()
        n_rows = matrix.shape[0]
        bound = 1.0 - _SHRINK
        a_casadi = _to_casadi(matrix)
        hessian, hessian_sparsity = self._hessian
        try:
            solver = casadi.conic(
                "constrained_spline",
                "piqp",
                {"h": hessian_sparsity, "a": a_casadi.sparsity()},
                options or _PIQP_OPTIONS,
            )
            out = solver(
                h=hessian,
                g=self._gradient,
                a=a_casadi,
                lba=offset - bound,
                uba=offset + bound,
                x0=start[1:-1].T.ravel(),
            )
        except RuntimeError as error:
            raise SolverError(f"the QP solver failed on {n_rows} constraint rows: {error}") from error
        stats = solver.stats()
        if not stats.get("success", False):
            raise _QPFailedSignal(str(stats.get("return_status")), n_rows)
        self._multipliers = np.asarray(out["lam_a"]).ravel()
        interior = np.asarray(out["x"]).reshape(self.dim, self.n_interior).T
        return self._full(interior)

    def polish(self, control_points: np.ndarray) -> np.ndarray | None:
        """The QP's optimum from the last solve's active rows, by one equality-constrained solve.

        After a round that only added a few rows (cuts refined where a curved constraint is still
        violated), the new optimum mostly keeps the last one's active rows plus the new violated ones.
        With those rows A_a held at their bounds b_a, the optimum is x = x0 - H^-1 A_a^T y with
        (A_a H^-1 A_a^T) y = A_a x0 - b_a, x0 the unconstrained minimizer and H banded. It is the QP's
        exact optimum if the KKT conditions hold, which are checked: every row within its bounds and
        every multiplier of the right sign. Otherwise None (then solve() runs PIQP).

        Args:
            control_points: Shape (N + 1, d), the current spline (to find the violated new rows).
        """
        if self._multipliers is None:
            return None
        matrix, offset, samples = self._matrix()
        known = len(self._multipliers)
        bound = 1.0 - _SHRINK
        scale = np.abs(self._multipliers).max(initial=0.0)
        side = np.zeros(matrix.shape[0])
        side[:known] = np.sign(self._multipliers) * (np.abs(self._multipliers) > 1e-8 * scale)
        if known < matrix.shape[0]:  # rows added since: active where the current spline violates them,
            value = matrix[known:] @ control_points[1:-1].T.ravel() - offset[known:]
            side[known:] = np.sign(value) * (np.abs(value) > bound)
            # and a refined cut takes over from its sample's earlier cuts (nearly parallel to it)
            refined = np.isin(samples[:known], samples[known:][side[known:] != 0])
            if refined.any():
                directions = self.rows()[1][:known]
                if self.kind is ConstraintType.CYLINDER:  # the along rows stay
                    tangents = self.frames[0, samples[:known]]
                    refined &= np.abs(np.sum(directions * tangents, axis=1)) < 0.5
                side[:known][refined] = 0.0
        ni = self.n_interior
        x0 = self.unconstrained()[1:-1].T.ravel()
        for _ in range(_POLISH_STEPS):  # a few active-set corrections of that guess
            active = np.flatnonzero(side)
            if len(active) == 0 or len(active) > _POLISH_ROWS:
                return None
            a = matrix[active].toarray()  # (m, d (N - 1))
            try:  # H = 2 blockdiag(M): H^-1 A_a^T block by block
                z = np.vstack(
                    [0.5 * scipy.linalg.solveh_banded(self.band, a[:, c * ni : (c + 1) * ni].T, check_finite=False)
                     for c in range(self.dim)]
                )  # fmt: skip
            except (np.linalg.LinAlgError, ValueError):
                return None
            schur, target = a @ z, a @ x0 - (offset[active] + side[active] * bound)
            try:
                y = scipy.linalg.cho_solve(scipy.linalg.cho_factor(schur, check_finite=False), target)
            except np.linalg.LinAlgError:  # dependent rows (two cuts of one sample): any exact solution
                y = np.linalg.lstsq(schur, target, rcond=None)[0]
                if np.abs(schur @ y - target).max() > 1e-9 * max(1.0, np.abs(target).max()):
                    return None
            x = x0 - z @ y
            wrong = side[active] * y < 0
            value = matrix @ x - offset
            over = np.abs(value) > 1.0
            if not wrong.any() and not over.any():  # KKT: feasible, multipliers of the right signs
                multipliers = np.zeros(matrix.shape[0])
                multipliers[active] = y
                self._multipliers = multipliers
                return self._full(x.reshape(self.dim, ni).T)
            if wrong.any():  # one change at a time keeps the rows independent: the row pulling most
                worst = int(np.argmin(side[active] * y))  # the wrong way leaves,
                side[active[worst]] = 0.0
            else:  # or the most violated row joins
                worst = int(np.argmax(np.abs(value)))
                side[worst] = np.sign(value[worst])
        return None

    def center_and_radius(self) -> tuple[np.ndarray, float]:
        """The least-squares spline at this N and the radius around it holding every feasible spline."""
        if self._center is None:
            band, rhs = self.problem.interior_system(0.0)
            try:
                interior = scipy.linalg.solveh_banded(band, rhs, check_finite=False)
            except np.linalg.LinAlgError:
                self._center = (self._full(np.zeros_like(rhs)), np.inf)
            else:
                mu = smallest_normal_eigenvalue(self.problem)
                radius = feasible_radius(mu, self.problem.weights, self.constraints, self.dim)
                self._center = (self._full(interior), radius)
        return self._center

    def phase_one(
        self, center: np.ndarray, radius: float
    ) -> tuple[float, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
        """The phase-1 LP on the working set's rows (see :func:`_phase_one`).

        Args:
            center: Shape (N + 1, d), the least-squares spline at this N.
            radius: from :func:`feasible_radius`.
        """
        if not self._rows:
            return -np.inf, None
        matrix, offset, _ = self._matrix()
        tau, used = phase_one(matrix, offset, radius, center[1:-1].T.ravel())
        if used is None:
            return tau, None
        return tau, tuple(r[used] for r in self.rows())

    def _full(self, interior: np.ndarray) -> np.ndarray:
        return np.vstack([self.problem.points[:1], interior, self.problem.points[-1:]])


_PIQP_OPTIONS = {
    "error_on_fail": False,
    "verbose": False,
    "print_problem": False,
    "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "verbose": False},
}


def _dense_band_to_sparse(band: np.ndarray) -> sp.csc_matrix:
    """Upper banded storage (as for scipy.linalg.solveh_banded) to a full symmetric sparse matrix."""
    p, n = band.shape[0] - 1, band.shape[1]
    offsets = range(min(p, n - 1) + 1)  # a small system has fewer diagonals than the band
    diagonals = [band[p - k, k:] for k in offsets]
    upper = sp.diags(diagonals, list(offsets), shape=(n, n))
    if len(offsets) == 1:
        return upper.tocsc()
    lower = sp.diags(diagonals[1:], [-k for k in offsets[1:]], shape=(n, n))
    return (upper + lower).tocsc()
