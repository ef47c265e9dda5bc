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

__all__ = ["SplineFitProblem", "basis_rows", "derivative_rows", "smoothing_spline"]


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
    spans: np.ndarray = field(init=False, repr=False)
    _basis_t: np.ndarray | None = field(init=False, repr=False, default=None)
    _design: sp.csr_matrix | None = field(init=False, repr=False, default=None)
    _normal_band: np.ndarray = field(init=False, repr=False)
    _moment: np.ndarray = field(init=False, repr=False)
    _gram: np.ndarray | None = field(init=False, repr=False, default=None)
    memo: dict = field(init=False, repr=False, default_factory=dict)  # derived data, per lambda

    def __post_init__(self) -> None:
        p = self.degree
        n_cp = self.n_control_points
        knots = clamped_uniform_knots(n_cp, p)
        n_spans = n_cp - p
        uniform = p == 3 and n_cp >= 8 and self.u.shape[0] > 1 and bool(np.all(np.diff(self.u) >= 0))
        if not uniform:
            self.spans, self._basis_t = basis_rows(knots, self.u, p)
            self._normal_band, self._moment = _normal_equations(self.spans - p, self._basis_t, self.weights,
                                                                self.points, n_cp, p)  # fmt: skip
            return
        local = self.u * n_spans
        index = np.clip(local.astype(np.int64), 0, n_spans - 1)  # as in basis_rows
        self.spans = index + p
        # The uniform spans (all but two at each end) from power sums of the local parameter t: the
        # uniform cubic basis is a fixed polynomial in t, so sum_j w_j B_a(t_j) B_b(t_j) over a span is
        # a fixed combination of sum_j w_j t_j^m (m <= 6), and likewise for the moments; the end
        # spans from the basis values themselves.
        lo, hi = np.searchsorted(index, 2), np.searchsorted(index, n_spans - 2)
        band = np.zeros((p + 1, n_cp))
        moment = np.zeros((n_cp, self.points.shape[1]))
        if hi > lo:
            _uniform_normal_equations(index[lo:hi], local[lo:hi] - index[lo:hi], self.weights[lo:hi],
                                      self.points[lo:hi], band, moment)  # fmt: skip
        for part in (slice(0, lo), slice(hi, None)):
            if len(self.u[part]):
                spans, rows = basis_rows(knots, self.u[part], p)
                end_band, end_moment = _normal_equations(
                    spans - p, rows, self.weights[part], self.points[part], n_cp, p
                )
                band += end_band
                moment += end_moment
        self._normal_band = band
        self._moment = moment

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
        spans, rows = derivative_rows(knots, self.u, self.degree)
        first = spans - self.degree
        out = rows[0, :, None] * control_points[first]
        for a in range(1, self.degree + 1):
            out += rows[a, :, None] * control_points[first + a]
        return out

    def evaluate_at(self, samples: np.ndarray, control_points: np.ndarray) -> np.ndarray:
        """Shape (k, d), s(u_j) at the given sample indices only (cheap for a few samples)."""
        p = self.degree
        if self._basis_t is None:  # the basis at those samples only
            knots = clamped_uniform_knots(self.n_control_points, p)
            spans, rows = basis_rows(knots, self.u[samples], p)
        else:
            spans, rows = self.spans[samples], self._basis_t[:, samples]
        first = spans - p
        out = rows[0, :, None] * control_points[first]
        for a in range(1, p + 1):
            out += rows[a, :, None] * control_points[first + a]
        return out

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

    def normal_matrix(self) -> np.ndarray:
        """Shape (N + 1, N + 1), dense B^T W B (for tests and small problems)."""
        p, n_cp = self.degree, self.n_control_points
        dense = np.zeros((n_cp, n_cp))
        for offset in range(p + 1):
            idx = np.arange(offset, n_cp)
            dense[idx - offset, idx] = self._normal_band[p - offset, offset:]
            dense[idx, idx - offset] = self._normal_band[p - offset, offset:]
        return dense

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


# The uniform cubic B-spline basis as polynomials in the span's local parameter t:
# B_a(t) = sum_k _CUBIC[a, k] t^k (B_0 = (1 - t)^3 / 6, ..., B_3 = t^3 / 6).
_CUBIC = np.array([[1, -3, 3, -1], [4, 0, -6, 3], [1, 3, 3, -3], [0, 0, 0, 1]], dtype=float) / 6.0
_PAIRS = [(a, b) for a in range(4) for b in range(a, 4)]
# B_a B_b = sum_m _PRODUCTS[pair, m] t^m, m = 0..6.
_PRODUCTS = np.array([np.convolve(_CUBIC[a], _CUBIC[b]) for a, b in _PAIRS])


def _uniform_normal_equations(
    index: np.ndarray, t: np.ndarray, weights: np.ndarray, points: np.ndarray, band: np.ndarray, moment: np.ndarray
) -> None:
    """Add the uniform spans' share of B^T W B (banded) and B^T W q from power sums of t.

    Args:
        index: Shape (k,), sorted span indices (first control point of each sample's span).
        t: Shape (k,), the local parameter in [0, 1].
        weights, points: Shapes (k,) and (k, d).
        band, moment: the accumulators, shapes (4, N + 1) and (N + 1, d).
    """
    dim = points.shape[1]
    rows = np.empty((7 + 4 * dim, t.shape[0]))
    rows[0] = weights
    for m in range(1, 7):
        np.multiply(rows[m - 1], t, out=rows[m])  # w t^m
    for c in range(dim):
        for k in range(4):
            np.multiply(rows[k], points[:, c], out=rows[7 + 4 * c + k])  # w t^k q_c
    starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])
    present = index[starts]
    sums = np.add.reduceat(rows, starts, axis=1)
    pair_sums = _PRODUCTS @ sums[:7]
    for k, (a, b) in enumerate(_PAIRS):
        band[3 - (b - a), present + b] += pair_sums[k]
    for c in range(dim):
        basis_moments = _CUBIC @ sums[7 + 4 * c : 7 + 4 * c + 4]  # (4, spans)
        for a in range(4):
            moment[present + a, c] += basis_moments[a]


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
