"""Smoothing B-splines with fixed end points, paper 000 eq. (5), (9), (23).

For a fixed number of control points the cost
    J(P) = sum_j w_j ||s(u_j) - q_j||^2 + lambda * integral ||s''(u)||^2 du
is a quadratic in the internal control points p_1..p_{N-1} (p_0 = q_0 and p_N = q_n are fixed so
that the first and last samples are interpolated exactly). Its Hessian is banded (half-bandwidth
p), so the closed form (23) is a banded Cholesky solve, linear in the number of samples.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from app.errors import InvalidParameterError
from app.metrics import approximation_error
from app.splines.bspline import BSpline, basis_functions, clamped_uniform_knots, roughness_matrix
from app.splines.moments import BinnedMoments

__all__ = ["SplineFitProblem", "basis_rows", "combine_rows", "derivative_rows", "smoothing_spline"]


@dataclass
class SplineFitProblem:
    """The least-squares data of one demonstration for one number of control points.

    Built once per N and reused for every lambda and every tolerance: the minimum-N search, the
    constrained solve and the live sliders all share it.

    Attributes:
        u: Shape (n + 1,), sample parameters in [0, 1].
        points: Shape (n + 1, d), the samples q_j.
        weights: Shape (n + 1,), w_j > 0.
        n_control_points: N + 1.
        degree: p.
    """

    u: np.ndarray
    points: np.ndarray
    weights: np.ndarray
    n_control_points: int
    degree: int = 3
    moments: BinnedMoments | None = field(default=None, repr=False, compare=False)
    _spans: np.ndarray | None = field(init=False, repr=False, default=None)
    _basis_t: np.ndarray | None = field(init=False, repr=False, default=None)
    _design: sp.csr_matrix | None = field(init=False, repr=False, default=None)
    _normal_band: np.ndarray = field(init=False, repr=False)
    _moment: np.ndarray = field(init=False, repr=False)
    _gram: np.ndarray | None = field(init=False, repr=False, default=None)
    memo: dict = field(init=False, repr=False, default_factory=dict)  # derived data, per lambda

    def __post_init__(self) -> None:
        p = self.degree
        n_cp = self.n_control_points
        # Given moments were made for sorted samples: the O(n) check runs only without them.
        uniform = p == 3 and n_cp >= 8 and (self.moments is not None or BinnedMoments.applies(self.u, p))
        if uniform:
            # Clamped uniform cubic knots: the normal equations from binned power sums of the local
            # parameter (app.splines.moments), without the basis at every sample.
            if self.moments is None:
                self.moments = BinnedMoments.of(self.u, self.weights, self.points)
            self._normal_band, self._moment = self.moments.normal_equations(n_cp)
            return
        knots = clamped_uniform_knots(n_cp, p)
        self._spans, self._basis_t = basis_rows(knots, self.u, p)
        self._normal_band, self._moment = _normal_equations(self._spans - p, self._basis_t, self.weights,
                                                            self.points, n_cp, p)  # fmt: skip

    @property
    def spans(self) -> np.ndarray:
        """Shape (n + 1,), the knot span of every sample (computed when first needed)."""
        if self._spans is None:
            n_spans = self.n_control_points - self.degree
            index = np.clip((self.u * n_spans).astype(np.int64), 0, n_spans - 1)  # as in basis_rows
            self._spans = index + self.degree
        return self._spans

    @property
    def basis_t(self) -> np.ndarray:
        """Shape (p + 1, n + 1): basis_t[a, j] = B_{spans[j] - p + a}(u_j) (computed when first needed)."""
        if self._basis_t is None:
            knots = clamped_uniform_knots(self.n_control_points, self.degree)
            _, self._basis_t = basis_rows(knots, self.u, self.degree)
        return self._basis_t

    @property
    def basis(self) -> np.ndarray:
        """Shape (n + 1, p + 1): basis[j, a] = B_{spans[j] - p + a}(u_j)."""
        return self.basis_t.T

    @property
    def design(self) -> sp.csr_matrix:
        """The design matrix B, shape (n + 1, N + 1): one row of p + 1 basis values per sample."""
        if self._design is None:
            p, n = self.degree, self.spans.shape[0]
            columns = ((self.spans - p)[:, None] + np.arange(p + 1)).ravel()
            indptr = np.arange(0, (p + 1) * n + 1, p + 1)
            values = np.ascontiguousarray(self.basis_t.T).ravel()
            self._design = sp.csr_matrix((values, columns, indptr), shape=(n, self.n_control_points))
        return self._design

    def velocity(self, control_points: np.ndarray) -> np.ndarray:
        """Shape (n + 1, d), ds/du at every sample."""
        knots = clamped_uniform_knots(self.n_control_points, self.degree)
        return combine_rows(*derivative_rows(knots, self.u, self.degree), control_points)

    def evaluate_at(self, samples: np.ndarray, control_points: np.ndarray) -> np.ndarray:
        """Shape (k, d), s(u_j) at the given sample indices only (cheap for a few samples)."""
        p = self.degree
        if self._basis_t is None:  # the basis at those samples only
            knots = clamped_uniform_knots(self.n_control_points, p)
            spans, rows = basis_rows(knots, self.u[samples], p)
        else:
            spans, rows = self.spans[samples], self._basis_t[:, samples]
        return combine_rows(spans, rows, control_points)

    @property
    def gram(self) -> np.ndarray:
        """Shape (N + 1, N + 1), the exact roughness Gram matrix (J2 = tr(P^T G P))."""
        if self._gram is None:
            self._gram = _uniform_gram(self.n_control_points, self.degree)
        return self._gram

    @property
    def end_points(self) -> np.ndarray:
        """Shape (2, d): p_0 = q_0 and p_N = q_n."""
        return self.points[[0, -1]]

    def interior_system(self, lam: float) -> tuple[np.ndarray, np.ndarray]:
        """The quadratic in the internal control points: J = tr(X^T M X) - 2 tr(b^T X) + const.

        Returns:
            band: Shape (p + 1, N - 1), M = B_I^T W B_I + lambda G_II in upper banded storage.
            rhs: Shape (N - 1, d), b = B_I^T W q - (B_I^T W B_E + lambda G_IE) P_E.
        """
        key = ("interior_system", float(lam))
        if key not in self.memo:
            self.memo[key] = self._interior_system(lam)
        return self.memo[key]

    def _interior_system(self, lam: float) -> tuple[np.ndarray, np.ndarray]:
        p, n_cp = self.degree, self.n_control_points
        band = self._normal_band[:, 1:-1].copy()
        rhs = self._moment[1:-1].copy()
        ends = self.end_points
        # Coupling of the internal unknowns with the two fixed end control points.
        coupling = np.zeros((n_cp - 2, 2))
        for k, column in enumerate((0, n_cp - 1)):
            for offset in range(1, p + 1):
                row = column + offset if k == 0 else column - offset
                if 1 <= row <= n_cp - 2:
                    i, j = (column, row) if k == 0 else (row, column)
                    coupling[row - 1, k] = self._normal_band[p - (j - i), j]
        if lam > 0:
            gram = self.gram
            for offset in range(p + 1):
                band[p - offset, offset:] += lam * np.diagonal(gram[1:-1, 1:-1], offset)
            coupling += lam * gram[1:-1][:, [0, -1]]
        rhs -= coupling @ ends
        return band, rhs

    def solve(self, lam: float) -> np.ndarray:
        """The closed-form smoothing spline, eq. (23), with end points fixed.

        Returns:
            Shape (N + 1, d), all control points.

        Raises:
            numpy.linalg.LinAlgError: the normal matrix is singular (some basis function has no
                sample in its support and lambda = 0).
        """
        band, rhs = self.interior_system(lam)
        interior = scipy.linalg.solveh_banded(band, rhs, check_finite=False)
        return np.vstack([self.points[:1], interior, self.points[-1:]])

    def evaluate(self, control_points: np.ndarray) -> np.ndarray:
        """Shape (n + 1, d), s(u_j) at every sample."""
        return self.design @ control_points

    def deviations(self, control_points: np.ndarray) -> np.ndarray:
        """Shape (n + 1, d), s(u_j) - q_j."""
        return self.evaluate(control_points) - self.points

    def approximation_error(self, control_points: np.ndarray) -> float:
        """J1 = sum_j w_j ||s(u_j) - q_j||^2, eq. (16) with weights."""
        return approximation_error(self.evaluate(control_points), self.points, self.weights)

    def roughness(self, control_points: np.ndarray) -> float:
        """J2 = tr(P^T G P)."""
        return float(np.einsum("ad,ab,bd->", control_points, self.gram, control_points))

    def cost(self, control_points: np.ndarray, lam: float) -> float:
        """J = J1 + lambda J2, eq. (5)."""
        return self.approximation_error(control_points) + lam * self.roughness(control_points)

    def quadratic_cost(self, control_points: np.ndarray, lam: float) -> float:
        """J of eq. (5) from the quadratic in the internal control points, tr(X^T M X) - 2 tr(b^T X) + J(X = 0):
        no pass over the samples (J at X = 0 is evaluated once per lambda and kept)."""
        band, rhs = self.interior_system(lam)
        key = ("cost_at_zero", float(lam))
        if key not in self.memo:
            zero = control_points.copy()
            zero[1:-1] = 0.0
            self.memo[key] = self.cost(zero, lam)
        x = control_points[1:-1]
        p = band.shape[0] - 1
        mx = band[p][:, None] * x  # diagonal
        for k in range(1, p + 1):  # upper band row p - k holds the k-th superdiagonal at columns k..
            mx[:-k] += band[p - k, k:][:, None] * x[k:]
            mx[k:] += band[p - k, k:][:, None] * x[:-k]
        return float(np.sum(x * mx) - 2.0 * np.sum(rhs * x) + self.memo[key])


def _normal_equations(
    first: np.ndarray, basis_t: np.ndarray, weights: np.ndarray, points: np.ndarray, n_cp: int, p: int
) -> tuple[np.ndarray, np.ndarray]:
    """B^T W B in upper banded storage, shape (p + 1, N + 1), and B^T W q, shape (N + 1, d), from basis values."""
    weighted = basis_t * weights
    pairs = [(a, b) for a in range(p + 1) for b in range(a, p + 1)]
    dim = points.shape[1]
    points_t = np.ascontiguousarray(points.T)
    rows = np.empty((len(pairs) + (p + 1) * dim, weights.shape[0]))
    for k, (a, b) in enumerate(pairs):
        np.multiply(weighted[a], basis_t[b], out=rows[k])
    for a in range(p + 1):
        for c in range(dim):
            np.multiply(weighted[a], points_t[c], out=rows[len(pairs) + a * dim + c])
    present, sums = _span_sums(first, rows, n_cp)
    band = np.zeros((p + 1, n_cp))
    for k, (a, b) in enumerate(pairs):
        band[p - (b - a), present + b] += sums[k]
    moment = np.zeros((n_cp, dim))
    for a in range(p + 1):
        moment[present + a] += sums[len(pairs) + a * dim : len(pairs) + (a + 1) * dim].T
    return band, moment


@functools.lru_cache(maxsize=64)
def _uniform_gram(n_control_points: int, degree: int) -> np.ndarray:
    """The roughness Gram matrix on clamped uniform knots: it depends on N and p only (kept, read-only)."""
    gram = roughness_matrix(clamped_uniform_knots(n_control_points, degree), degree)
    gram.flags.writeable = False
    return gram


def combine_rows(spans: np.ndarray, rows: np.ndarray, control_points: np.ndarray) -> np.ndarray:
    """Shape (k, d): sum over a of rows[a] P_(span - p + a), the spline (or a derivative) at k points.

    Args:
        spans: Shape (k,), the knot spans of basis_rows or derivative_rows.
        rows: Shape (p + 1, k), their basis values (or derivatives).
        control_points: Shape (N + 1, d).
    """
    p = rows.shape[0] - 1
    first = spans - p
    out = rows[0, :, None] * control_points[first]
    for a in range(1, p + 1):
        out += rows[a, :, None] * control_points[first + a]
    return out


def basis_rows(knots: np.ndarray, u: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Knot spans, shape (k,), and basis values transposed, shape (p + 1, k), at sorted or any u.

    Clamped uniform cubic knots (the only ones this project builds) take the uniform cubic
    B-spline polynomials on every span whose surrounding knots are equally spaced, with the span
    found arithmetically; the two spans at each end (and any other degree) use the recursion.
    """
    n_cp = len(knots) - p - 1
    n_spans = n_cp - p
    if p != 3 or n_cp < 8:
        spans, values = basis_functions(knots, u, p)
        return spans, np.ascontiguousarray(values[0].T)
    local = u * n_spans
    index = np.clip(local.astype(np.int64), 0, n_spans - 1)  # u in [0, 1]: floor, u = 1 in the last span
    t = local - index
    s = 1.0 - t
    t2 = t * t
    t3 = t2 * t
    rows = np.empty((4, u.shape[0]))
    rows[0] = s * s * s / 6.0
    rows[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0
    rows[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0
    rows[3] = t3 / 6.0
    spans = index + p
    ends = np.flatnonzero((index < 2) | (index > n_spans - 3))
    if ends.size:
        rows[:, ends] = _recursive_end_values(knots, u[ends], spans[ends], p).T
    return spans, rows


def derivative_rows(knots: np.ndarray, u: np.ndarray, p: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Knot spans, shape (k,), and first derivatives d B / du of the basis, shape (p + 1, k).

    As :func:`basis_rows`: the uniform cubic polynomials' derivatives on the uniform spans, the
    recursion (Piegl & Tiller A2.3) on the two spans at each end and for other degrees.
    """
    n_cp = len(knots) - p - 1
    n_spans = n_cp - p
    if p != 3 or n_cp < 8:
        spans, values = basis_functions(knots, u, p, derivatives=1)
        return spans, np.ascontiguousarray(values[1].T)
    local = u * n_spans
    index = np.clip(local.astype(np.int64), 0, n_spans - 1)
    t = local - index
    s = 1.0 - t
    t2 = t * t
    rows = np.empty((4, u.shape[0]))
    half = 0.5 * n_spans  # d/du = n_spans d/dt
    rows[0] = -half * s * s
    rows[1] = half * (3.0 * t2 - 4.0 * t)
    rows[2] = half * (-3.0 * t2 + 2.0 * t + 1.0)
    rows[3] = half * t2
    spans = index + p
    ends = np.flatnonzero((index < 2) | (index > n_spans - 3))
    if ends.size:
        _, values = basis_functions(knots, u[ends], p, derivatives=1)
        rows[:, ends] = values[1].T
    return spans, rows


def _recursive_end_values(knots: np.ndarray, u: np.ndarray, spans: np.ndarray, p: int) -> np.ndarray:
    from app.splines.bspline import _recursive_values  # the general recursion, shape (k, p + 1)

    return _recursive_values(knots, u, spans, p)


def _span_sums(first: np.ndarray, rows: np.ndarray, n_cp: int) -> tuple[np.ndarray, np.ndarray]:
    """Sums of each row of ``rows`` (shape (r, k)) over the samples of each occupied span.

    Returns:
        present: Shape (m,), the first control point index of every span holding a sample.
        sums: Shape (r, m).
    """
    if first.shape[0] > 1 and np.all(first[1:] >= first[:-1]):
        starts = np.flatnonzero(np.r_[True, first[1:] != first[:-1]])
        return first[starts], np.add.reduceat(rows, starts, axis=1)
    present = np.unique(first)
    sums = np.stack([np.bincount(first, row, minlength=n_cp)[present] for row in rows])
    return present, sums


def smoothing_spline(
    u: np.ndarray,
    points: np.ndarray,
    n_control_points: int,
    lam: float,
    weights: np.ndarray | None = None,
    degree: int = 3,
) -> BSpline:
    """The smoothing B-spline of eq. (5); lambda = 0 gives the least-squares approximating spline.

    Args:
        u: Shape (n + 1,), increasing sample parameters from 0 to 1.
        points: Shape (n + 1, d), the samples q_j.
        n_control_points: N + 1 >= degree + 1.
        lam: lambda >= 0, the weight of the roughness J2.
        weights: Shape (n + 1,), w_j > 0; ones by default.
        degree: p.
    """
    if lam < 0 or not np.isfinite(lam):
        raise InvalidParameterError(f"lambda must be a finite number >= 0, got {lam}")
    points = np.asarray(points, dtype=float)
    if weights is None:
        weights = np.ones(points.shape[0])
    problem = SplineFitProblem(
        np.asarray(u, dtype=float), points, np.asarray(weights, dtype=float), n_control_points, degree
    )
    return BSpline(problem.solve(lam), degree)
