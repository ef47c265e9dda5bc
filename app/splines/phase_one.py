"""The phase-1 LP and its Farkas certificate: proving that no spline meets a set of sample constraints.

The LP, minimize tau subject to |a_i x - c_i| <= 1 + tau for the scaled rows a_i of a working set
(every row implied by its sample's box, ball or cylinder constraint) and |x - x_ls| <= R, is a
relaxation of the constrained problem at one N: R bounds the distance of every feasible spline from
the least-squares one (:func:`feasible_radius`). Its optimum tau* > 0 therefore shows that the N is
infeasible, and the LP's multipliers y are the certificate, checked here in floating point rather
than taken on trust: with r = A^T y (zero up to rounding), every x in the box meeting the rows has
0 ~ y^T A x <= sum y+ (c + 1) - sum y- (c - 1), and that bound plus R ||r||_1 must be negative.
"""

from __future__ import annotations

import casadi
import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse as sp

from app.splines.bspline import clamped_uniform_knots
from app.splines.constraints import ConstraintType, SampleConstraints
from app.splines.qp_matrices import constraint_matrix, to_casadi
from app.splines.smoothing import SplineFitProblem, basis_rows

__all__ = ["feasible_radius", "phase_one", "rows_phase_one", "smallest_normal_eigenvalue"]

_PHASE_ONE_REGULARIZATION = 1e-8
_CERTIFIED = 1e-9  # tau* and the Farkas bound must clear rounding by this much
_LP_OPTIONS = {  # the certificate is checked afterwards, so the LP need not be solved to 1e-10
    "error_on_fail": False,
    "verbose": False,
    "print_problem": False,
    "piqp": {"eps_abs": 1e-7, "eps_rel": 1e-7, "verbose": False},
}


def feasible_radius(smallest_eigenvalue: float, weights: np.ndarray, constraints: SampleConstraints, dim: int) -> float:
    """R with ||X - X_ls||_F <= R for every spline meeting every sample's constraint.

    A feasible spline has B_I X = T + E with every row e_j inside its sample's set, so
    X - X_ls = (B_I^T W B_I)^-1 B_I^T W E and ||X - X_ls||_F <= ||W^1/2 E||_F / sqrt(mu_min),
    mu_min the smallest eigenvalue of B_I^T W B_I, with ||e_j|| at most rho_j (ball),
    sqrt(F^2 + 1) rho_j (cylinder) or ||rho_j||_2 (box). This bounds the phase-1 LP, which keeps
    the LP a relaxation of the full problem while making its certificate independent of scale.

    Args:
        smallest_eigenvalue: mu_min of B_I^T W B_I (see :func:`smallest_normal_eigenvalue`).
        weights: Shape (n + 1,), w_j.
        constraints: the samples' constraints.
        dim: d, the dimension of the samples.
    """
    rho = constraints.tolerance
    if rho.ndim == 2:
        reach2 = np.sum(rho * rho, axis=1)
    elif constraints.kind is ConstraintType.CYLINDER:
        reach2 = (1.0 + constraints.along**2) * rho * rho
    elif constraints.kind is ConstraintType.BOX:
        reach2 = dim * rho * rho
    else:
        reach2 = rho * rho
    mu = float(smallest_eigenvalue)
    if not mu > 0:
        return np.inf
    return float(np.sqrt(np.sum(weights * reach2) / mu))


def smallest_normal_eigenvalue(problem: SplineFitProblem) -> float:
    """mu_min of B_I^T W B_I, the least-squares normal matrix of the internal control points."""
    key = "smallest_normal_eigenvalue"
    if key not in problem.memo:
        band, _ = problem.interior_system(0.0)
        values = scipy.linalg.eigvals_banded(band, select="i", select_range=(0, 0), check_finite=False)
        problem.memo[key] = float(values[0])
    return problem.memo[key]


def rows_phase_one(
    u: np.ndarray,
    points: np.ndarray,
    n_control_points: int,
    rows: tuple[np.ndarray, np.ndarray, np.ndarray],
    center: np.ndarray,
    radius: float,
) -> tuple[float, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """The phase-1 LP of given rows at another N, from the basis at their samples only.

    A row |d^T e_j| <= 1 / s holds for every spline meeting sample j's constraint whatever N is,
    so a certificate found at one N is a cheap first try at its neighbours: the LP involves only
    the few control points those samples see.

    Args:
        u, points: the samples, shapes (n + 1,) and (n + 1, d).
        n_control_points: N + 1.
        rows: (samples, directions, scales) of the rows.
        center: Shape (N + 1, d), the least-squares spline at this N.
        radius: from :func:`feasible_radius` at this N.

    Returns:
        (tau*, the certificate's rows) when infeasibility is proven, else (tau* or -inf, None).
    """
    p = 3
    samples, directions, scales = rows
    knots = clamped_uniform_knots(n_control_points, p)
    spans, basis_t = basis_rows(knots, u[samples], p)
    target = points[samples].copy()
    first, last = spans - p == 0, spans == n_control_points - 1
    target[first] -= basis_t[0, first, None] * points[0]
    target[last] -= basis_t[p, last, None] * points[-1]
    matrix, offset = constraint_matrix(spans, basis_t, target, directions, scales, n_control_points - 2, p)
    tau, used = phase_one(matrix, offset, radius, center[1:-1].T.ravel())
    return tau, None if used is None else tuple(r[used] for r in rows)


def phase_one(
    matrix: sp.csc_matrix, offset: np.ndarray, radius: float, center: np.ndarray
) -> tuple[float, np.ndarray | None]:
    """min tau s.t. |a_i x - c_i| <= 1 + tau, |x - center| <= radius; a checked certificate if tau* > 0.

    The box |x - center| <= radius holds for every feasible spline (:func:`feasible_radius`), so
    the LP is a relaxation of the full problem, and bounded.

    Returns:
        (tau*, mask of the rows carrying the certificate) when infeasibility is proven;
        (tau* or -inf, None) otherwise.
    """
    if not np.isfinite(radius):
        return -np.inf, None
    offset = offset - matrix @ center  # in x - center the offsets are the rows' ratios at the center
    matrix = sp.csc_matrix(matrix)
    used_columns = np.flatnonzero(np.diff(matrix.indptr))
    matrix = matrix[:, used_columns]  # control points no row sees are free: dropping them changes nothing
    solved = _phase_one_piqp(matrix, offset, radius) or _phase_one_highs(matrix, offset, radius)
    if solved is None:
        return -np.inf, None
    tau, upper, lower = solved
    total = upper.sum() + lower.sum()
    if tau <= _CERTIFIED or total <= 0:
        return tau, None
    y = (upper - lower) / total
    # Farkas: every x meeting all rows has y^T A x <= sum y+ (c + 1) - sum y- (c - 1) =: bound, and
    # inside the box y^T A x = r^T x >= -radius ||r||_1 with r = A^T y (zero up to rounding), so
    # bound + radius ||r||_1 < 0 proves that no x in the box meets them: a check in floating point of
    # whatever multipliers the solver returned.
    bound = float(np.sum(np.maximum(y, 0) * (offset + 1.0)) - np.sum(np.maximum(-y, 0) * (offset - 1.0)))
    residual = float(np.abs(matrix.T @ y).sum())
    if bound + radius * residual >= -_CERTIFIED:
        return -np.inf, None
    return tau, np.abs(y) > 1e-9


def _phase_one_piqp(
    matrix: sp.csc_matrix, offset: np.ndarray, radius: float
) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(tau*, multipliers of the upper rows, of the lower rows), both >= 0; None if PIQP fails."""
    n_rows, n_x = matrix.shape
    ones = sp.csc_matrix(np.ones((n_rows, 1)))
    # Rows [A, -1] z <= c + 1 and [A, +1] z >= c - 1, with z = (x, tau).
    a_lp = sp.vstack([sp.hstack([matrix, -ones]), sp.hstack([matrix, ones])]).tocsc()
    # A vanishing proximal term: PIQP often runs a pure LP to its iteration limit, a strictly convex
    # QP it solves; the certificate is checked afterwards whatever produced it.
    h_lp = sp.identity(n_x + 1, format="csc") * _PHASE_ONE_REGULARIZATION
    a_casadi, h_casadi = to_casadi(a_lp), to_casadi(h_lp)
    gradient = np.zeros(n_x + 1)
    gradient[-1] = 1.0
    inf = np.full(n_rows, np.inf)
    box = min(radius, 1e6)
    lower_x, upper_x = np.full(n_x + 1, -box), np.full(n_x + 1, box)
    lower_x[-1], upper_x[-1] = -1.0, 1e6  # 1 + tau >= 0
    try:
        solver = casadi.conic(
            "constrained_spline_phase_one", "piqp", {"h": h_casadi.sparsity(), "a": a_casadi.sparsity()},
            _LP_OPTIONS,
        )  # fmt: skip
        out = solver(
            h=h_casadi, g=gradient, a=a_casadi, lba=np.r_[-inf, offset - 1.0], uba=np.r_[offset + 1.0, inf],
            lbx=lower_x, ubx=upper_x,
        )  # fmt: skip
    except RuntimeError:
        return None
    if not solver.stats().get("success", False):
        return None
    multipliers = np.asarray(out["lam_a"]).ravel()
    tau = float(np.asarray(out["x"])[-1, 0])
    return tau, np.maximum(multipliers[:n_rows], 0.0), np.maximum(-multipliers[n_rows:], 0.0)


def _phase_one_highs(
    matrix: sp.csc_matrix, offset: np.ndarray, radius: float
) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The same LP by HiGHS's simplex (scipy), when PIQP does not converge."""
    n_rows, n_x = matrix.shape
    ones = sp.csc_matrix(np.ones((n_rows, 1)))
    a_ub = sp.vstack([sp.hstack([matrix, -ones]), sp.hstack([-matrix, -ones])]).tocsc()
    cost = np.zeros(n_x + 1)
    cost[-1] = 1.0
    box = min(radius, 1e6)
    bounds = [(-box, box)] * n_x + [(-1.0, None)]
    result = scipy.optimize.linprog(
        cost, A_ub=a_ub, b_ub=np.r_[offset + 1.0, 1.0 - offset], bounds=bounds, method="highs"
    )
    if result.status != 0:
        return None
    marginals = -np.asarray(result.ineqlin.marginals)  # >= 0 for a minimization
    return float(result.x[-1]), np.maximum(marginals[:n_rows], 0.0), np.maximum(marginals[n_rows:], 0.0)
