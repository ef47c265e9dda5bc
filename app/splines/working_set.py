"""The working set of the constrained smoothing QP (paper 000 Alg. 1, second stage; app.splines.solve).

The objective J1 + lambda J2 is fixed per N and lambda; rows are added per constrained sample and cut
direction: a box gives one row per axis, a ball or the radial part of a cylinder an outer slab
|d^T e| <= rho whose direction d is refined where the samples still violate. Rows are scaled by 1 / rho_j
so that the solver's absolute tolerance is a tolerance on the violation ratio.
"""

from __future__ import annotations

import functools

import casadi
import numpy as np
import scipy.linalg
import scipy.sparse as sp

from app.errors import SolverError
from app.splines.constraints import ConstraintType, SampleConstraints
from app.splines.phase_one import feasible_radius, phase_one, smallest_normal_eigenvalue
from app.splines.qp_matrices import band_to_sparse, constraint_matrix, to_casadi
from app.splines.smoothing import SplineFitProblem

__all__ = ["CONVERGED", "NEAR", "QPFailedSignal", "WorkingSetQP"]

CONVERGED = 1e-7  # a relaxation this close to feasible is accepted as the optimum
NEAR = 0.95  # samples above this ratio join the working set before they are violated
_SHRINK = 1e-8  # the QP aims slightly inside the tolerance, so rounding never leaves it
_ROUNDING = 1e-9  # added to every move in updated_ratios (units of the samples), for rounding
_POLISH_ROWS = 600  # the most active rows of a polish: a dense m x m factorization a step (~10 ms at 600)
_POLISH_STEPS = 12  # active-set corrections a polish tries before PIQP takes over


class QPFailedSignal(Exception):  # noqa: N818 (control flow, never raised to callers)
    def __init__(self, status: str, rows: int) -> None:
        super().__init__(status)
        self.status, self.rows = status, rows


class WorkingSetQP:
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
            hessian = to_casadi(sp.block_diag([2.0 * band_to_sparse(self.band)] * self.dim, format="csc"))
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
                dense = band_to_sparse(self.band).toarray()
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
        """(Ratios exact wherever they may exceed NEAR and upper bounds below it elsewhere; whether all
        are exact).

        The basis is non-negative and sums to one, so a sample's deviation moves by at most the
        largest move of its span's p + 1 control points, and its ratio by at most that times
        ``_lipschitz``. Only the samples whose bound exceeds NEAR are evaluated again: the rest can
        neither be violated nor join the working set (extend takes ratios above NEAR), so the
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
        uncertain = np.flatnonzero(bound > NEAR)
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
        candidates = self.interior_samples[ratios[self.interior_samples] > NEAR]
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
            violated = candidates[self._constrained[candidates] & (ratios[candidates] > 1.0 + CONVERGED)]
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
        matrix, offset = constraint_matrix(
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
        a_casadi = to_casadi(matrix)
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
            raise QPFailedSignal(str(stats.get("return_status")), n_rows)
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
