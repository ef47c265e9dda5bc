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
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi
import numpy as np
import scipy.linalg
import scipy.sparse as sp

from app.errors import BudgetExceededError, SolverError
from app.splines.constraints import ConstraintType, violation_ratios
from app.splines.smoothing import SplineFitProblem

__all__ = ["ConstrainedSolution", "solve_constrained"]

FEASIBILITY_TOLERANCE = 1e-6  # the contract: every sample within (1 + 1e-6) rho_j
_SHRINK = 1e-8  # the QP aims slightly inside the tolerance, so rounding never leaves it
_CONVERGED = 1e-7  # a relaxation this close to feasible is accepted as the optimum
_NEAR = 0.95  # samples above this ratio join the working set before they are violated
SOLVER_NAME = "casadi/piqp (working set)"


@dataclass(frozen=True)
class ConstrainedSolution:
    """Result of the constrained smoothing problem.

    Attributes:
        control_points: Shape (N + 1, d), the optimal control points.
        objective: J = J1 + lambda J2 at the solution.
        lower_bound: J of the last relaxation; the optimum lies in [lower_bound, objective].
        max_violation_ratio: max over samples of deviation / rho_j (<= 1 + 1e-6 when feasible).
        optimal: True when the working set converged (objective == optimum to solver accuracy).
        rounds: working-set rounds (QP solves).
        working_set_size: samples constrained in the last QP.
        status: a short human-readable account of how the solve ended.
        solver: name of the numerical solver.
    """

    control_points: np.ndarray
    objective: float
    lower_bound: float
    max_violation_ratio: float
    optimal: bool
    rounds: int
    working_set_size: int
    status: str
    solver: str = SOLVER_NAME

    @property
    def feasible(self) -> bool:
        """Every sample is inside its tolerance to within the contract's 1e-6."""
        return self.max_violation_ratio <= 1.0 + FEASIBILITY_TOLERANCE

    @property
    def optimality_gap(self) -> float:
        """Relative gap (objective - lower_bound) / objective, 0 when optimal."""
        return max(0.0, self.objective - self.lower_bound) / max(abs(self.objective), 1e-300)


def solve_constrained(
    problem: SplineFitProblem,
    lam: float,
    tolerance: np.ndarray,
    kind: ConstraintType,
    frames: np.ndarray | None = None,
    warm_start: np.ndarray | None = None,
    deadline: float | None = None,
    max_rounds: int = 60,
) -> ConstrainedSolution:
    """The constrained smoothing B-spline at a fixed number of control points.

    Args:
        problem: the fit data at the chosen N.
        lam: lambda >= 0.
        tolerance: Shape (n + 1,), or (n + 1, d) per axis for the box: rho_j > 0.
        kind: box, ball or cylinder.
        frames: Shape (3, n + 1, 3), cylinder frames (cylinder only).
        warm_start: Shape (N + 1, d), a feasible spline (the approximating spline of the search);
            the fallback should the working set not converge.
        deadline: time.perf_counter() value after which the solve stops.
        max_rounds: the largest number of working-set rounds.

    Raises:
        SolverError: the QP solver failed.
        BudgetExceededError: the deadline passed before any usable solution.
    """
    qp = _WorkingSetQP(problem, lam, tolerance, kind, frames)
    control_points = qp.unconstrained()
    ratios = qp.ratios(control_points)
    if ratios.max() <= 1.0:
        lower_bound = problem.cost(control_points, lam)
        return ConstrainedSolution(
            control_points,
            lower_bound,
            lower_bound,
            float(ratios.max()),
            True,
            0,
            0,
            "no constraint is active: the unconstrained smoothing spline is inside every tolerance",
        )
    rounds = 0
    converged = False
    while rounds < max_rounds:
        if deadline is not None and time.perf_counter() > deadline:
            break
        qp.extend(control_points, ratios)
        control_points = qp.solve(control_points)
        rounds += 1
        ratios = qp.ratios(control_points)
        if ratios.max() <= 1.0 + _CONVERGED:
            converged = True
            break
    lower_bound = problem.cost(control_points, lam)  # the last relaxation's optimum bounds the true one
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
    objective = problem.cost(control_points, lam)
    return ConstrainedSolution(
        control_points,
        objective,
        min(lower_bound, objective),
        float(ratios.max()),
        converged,
        rounds,
        qp.n_samples_constrained,
        status,
    )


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

    def __init__(
        self,
        problem: SplineFitProblem,
        lam: float,
        tolerance: np.ndarray,
        kind: ConstraintType,
        frames: np.ndarray | None,
    ) -> None:
        self.problem, self.kind, self.frames = problem, kind, frames
        self.tolerance = np.asarray(tolerance, dtype=float)
        self.dim = problem.points.shape[1]
        self.n_interior = problem.n_control_points - 2
        self.band, self.rhs = problem.interior_system(lam)
        # q_j minus the fixed end control points' share of s(u_j): e_j = B_I,j X - target_j. Only the
        # samples of the first and last spans see the end control points.
        p, last = problem.degree, problem.n_control_points - 1
        first_span = (problem.spans - p == 0)[:, None]
        last_span = (problem.spans == last)[:, None]
        q0, qn = problem.end_points
        self.target = problem.points - np.where(first_span, problem.basis[:, :1] * q0, 0.0)
        self.target -= np.where(last_span, problem.basis[:, p : p + 1] * qn, 0.0)
        self.interior_samples = np.arange(1, problem.points.shape[0] - 1)
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (samples, directions, scales)
        self._constrained = np.zeros(problem.points.shape[0], dtype=bool)
        key = ("qp_hessian", float(lam))
        if key not in problem.memo:  # built once per N and lambda, reused by every re-run
            hessian = sp.block_diag([2.0 * _dense_band_to_sparse(self.band)] * self.dim, format="csc")
            problem.memo[key] = _to_casadi(hessian)
        self._hessian = problem.memo[key]
        self._gradient = -2.0 * self.rhs.T.ravel()

    @property
    def n_samples_constrained(self) -> int:
        return int(self._constrained.sum())

    def unconstrained(self) -> np.ndarray:
        interior = scipy.linalg.solveh_banded(self.band, self.rhs, check_finite=False)
        return self._full(interior)

    def ratios(self, control_points: np.ndarray) -> np.ndarray:
        r = violation_ratios(self.problem.deviations(control_points), self.tolerance, self.kind, self.frames)
        r[[0, -1]] = 0.0  # interpolated exactly by construction
        return r

    def extend(self, control_points: np.ndarray, ratios: np.ndarray) -> None:
        """Constrain the samples near or over their tolerance; refine cuts where still violated."""
        candidates = self.interior_samples[ratios[self.interior_samples] > _NEAR]
        new = candidates[~self._constrained[candidates]]
        if self.kind is ConstraintType.BOX:
            if len(new):
                self._add_box(new)
        else:
            violated = candidates[self._constrained[candidates] & (ratios[candidates] > 1.0 + _CONVERGED)]
            if self.kind is ConstraintType.CYLINDER and len(new):
                self._add_rows(new, self.frames[0, new], 1.0 / self._rho(new))
            cut = np.concatenate([new, violated])
            if len(cut):
                self._add_rows(cut, self._cut_directions(control_points, cut), 1.0 / self._rho(cut))
        self._constrained[new] = True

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
        dev = self.problem.deviations(control_points)[samples]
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

    def solve(self, start: np.ndarray) -> np.ndarray:
        samples = np.concatenate([r[0] for r in self._rows])
        directions = np.concatenate([r[1] for r in self._rows])
        scales = np.concatenate([r[2] for r in self._rows])
        p = self.problem.degree
        n_rows = len(samples)
        spans = self.problem.spans[samples]
        basis = self.problem.basis[samples]
        rows, cols, vals = [], [], []
        for a in range(p + 1):
            index = spans - p + a - 1  # column among the internal control points
            keep = (index >= 0) & (index < self.n_interior)
            for c in range(self.dim):
                rows.append(np.flatnonzero(keep))
                cols.append(c * self.n_interior + index[keep])
                vals.append((directions[:, c] * basis[:, a] * scales)[keep])
        matrix = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n_rows, self.dim * self.n_interior),
        )
        offset = scales * np.einsum("jc,jc->j", directions, self.target[samples])
        bound = 1.0 - _SHRINK
        a_casadi = _to_casadi(matrix)
        try:
            solver = casadi.conic(
                "constrained_spline",
                "piqp",
                {"h": self._hessian.sparsity(), "a": a_casadi.sparsity()},
                {
                    "error_on_fail": False,
                    "verbose": False,
                    "print_problem": False,
                    "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "verbose": False},
                },
            )
            out = solver(
                h=self._hessian,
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
            raise SolverError(f"the QP solver stopped with status {stats.get('return_status')!r} on {n_rows} rows")
        interior = np.asarray(out["x"]).reshape(self.dim, self.n_interior).T
        return self._full(interior)

    def _full(self, interior: np.ndarray) -> np.ndarray:
        return np.vstack([self.problem.points[:1], interior, self.problem.points[-1:]])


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


def _to_casadi(matrix: sp.spmatrix) -> casadi.DM:
    matrix = sp.csc_matrix(matrix)
    matrix.sort_indices()
    sparsity = casadi.Sparsity(matrix.shape[0], matrix.shape[1], matrix.indptr.tolist(), matrix.indices.tolist())
    return casadi.DM(sparsity, matrix.data)
