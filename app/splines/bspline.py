"""Cubic (or any degree) B-splines on clamped uniform knots, paper 000 App. A.

Everything here is vectorized over the evaluation parameters: a whole demonstration of 57,000
samples is evaluated with a handful of numpy operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError

__all__ = [
    "BSpline",
    "basis_functions",
    "clamped_uniform_knots",
    "roughness_matrix",
]


def clamped_uniform_knots(n_control_points: int, degree: int = 3) -> np.ndarray:
    """The clamped uniform knot vector on [0, 1] (paper 000, App. A).

    Args:
        n_control_points: N + 1, the number of control points; at least degree + 1.
        degree: p, the polynomial degree.

    Returns:
        Shape (N + p + 2,): p + 1 zeros, the internal knots j / (N - p + 1) for j = 1..N - p,
        p + 1 ones.
    """
    if degree < 1:
        raise InvalidParameterError(f"degree must be >= 1, got {degree}")
    if n_control_points < degree + 1:
        raise InvalidParameterError(
            f"a degree-{degree} B-spline needs at least {degree + 1} control points, got {n_control_points}"
        )
    n_spans = n_control_points - degree
    interior = np.arange(1, n_spans) / n_spans
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def _find_spans(knots: np.ndarray, u: np.ndarray, degree: int) -> np.ndarray:
    n_control_points = len(knots) - degree - 1
    spans = np.searchsorted(knots, u, side="right") - 1
    # u = 1 belongs to the last non-empty span (the curve is closed on the right).
    return np.clip(spans, degree, n_control_points - 1)


def basis_functions(
    knots: np.ndarray, u: np.ndarray, degree: int = 3, derivatives: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """The non-zero basis functions and their derivatives at many parameters.

    Cox-de Boor recursion with derivatives (Piegl & Tiller, algorithm A2.3), vectorized over u.

    Args:
        knots: Shape (m + 1,), non-decreasing.
        u: Shape (k,), parameters in [knots[0], knots[-1]].
        degree: p.
        derivatives: highest derivative order wanted, 0..p.

    Returns:
        spans: Shape (k,), the knot span i of each parameter; the non-zero functions are
            B_{i-p}, ..., B_i.
        values: Shape (derivatives + 1, k, p + 1): values[r, :, a] is the r-th derivative of
            B_{span - p + a} at u.
    """
    u = np.asarray(u, dtype=float)
    p = degree
    spans = _find_spans(knots, u, p)
    if derivatives == 0:
        return spans, _basis_values(knots, u, spans, p)[None]
    return spans, _basis_derivatives(knots, u, spans, p, derivatives)


def _basis_derivatives(knots: np.ndarray, u: np.ndarray, spans: np.ndarray, p: int, derivatives: int) -> np.ndarray:
    k = u.shape[0]
    ndu = np.zeros((p + 1, p + 1, k))
    ndu[0, 0] = 1.0
    left = np.zeros((p + 1, k))
    right = np.zeros((p + 1, k))
    for j in range(1, p + 1):
        left[j] = u - knots[spans + 1 - j]
        right[j] = knots[spans + j] - u
        saved = np.zeros(k)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]  # knot differences (lower triangle)
            with np.errstate(divide="ignore", invalid="ignore"):
                temp = np.where(ndu[j, r] > 0, ndu[r, j - 1] / ndu[j, r], 0.0)
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    values = np.zeros((derivatives + 1, k, p + 1))
    values[0] = ndu[:, p].T
    for r in range(p + 1):
        a = np.zeros((2, p + 1, k))
        a[0, 0] = 1.0
        s1, s2 = 0, 1
        for order in range(1, derivatives + 1):
            d = np.zeros(k)
            rk = r - order
            pk = p - order
            if r >= order:
                with np.errstate(divide="ignore", invalid="ignore"):
                    a[s2, 0] = np.where(ndu[pk + 1, rk] != 0, a[s1, 0] / ndu[pk + 1, rk], 0.0)
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = order - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                with np.errstate(divide="ignore", invalid="ignore"):
                    a[s2, j] = np.where(
                        ndu[pk + 1, rk + j] != 0,
                        (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j],
                        0.0,
                    )
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                with np.errstate(divide="ignore", invalid="ignore"):
                    a[s2, order] = np.where(ndu[pk + 1, r] != 0, -a[s1, order - 1] / ndu[pk + 1, r], 0.0)
                d = d + a[s2, order] * ndu[r, pk]
            values[order, :, r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for order in range(1, derivatives + 1):
        values[order] *= factor
        factor *= p - order
    return values


def _basis_values(knots: np.ndarray, u: np.ndarray, spans: np.ndarray, p: int) -> np.ndarray:
    """Values only: the hot path of the minimum-N search.

    Cubic spans whose six surrounding knots are equally spaced (all but three at each end of a
    clamped uniform knot vector) use the uniform cubic B-spline polynomials; the others use the
    general recursion (Piegl & Tiller A2.2).
    """
    n_control_points = len(knots) - p - 1
    if p == 3 and n_control_points >= 8:
        interior = knots[p : n_control_points + 1]
        step = interior[1] - interior[0]
        if np.allclose(np.diff(interior), step, rtol=1e-12, atol=0):
            if np.all(np.diff(spans) >= 0):  # sorted parameters: the uniform spans are one slice
                lo, hi = np.searchsorted(spans, 5), np.searchsorted(spans, n_control_points - 3, side="right")
                values = np.empty((u.shape[0], 4))
                t = (u[lo:hi] - knots[spans[lo:hi]]) / step
                s = 1.0 - t
                t2 = t * t
                t3 = t2 * t
                values[lo:hi, 0] = s * s * s / 6.0
                values[lo:hi, 1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0
                values[lo:hi, 2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0
                values[lo:hi, 3] = t3 / 6.0
                values[:lo] = _recursive_values(knots, u[:lo], spans[:lo], p)
                values[hi:] = _recursive_values(knots, u[hi:], spans[hi:], p)
                return values
    return _recursive_values(knots, u, spans, p)


def _recursive_values(knots: np.ndarray, u: np.ndarray, spans: np.ndarray, p: int) -> np.ndarray:
    values = np.zeros((p + 1, u.shape[0]))
    values[0] = 1.0
    left = [None] + [u - knots[spans + 1 - j] for j in range(1, p + 1)]
    right = [None] + [knots[spans + j] - u for j in range(1, p + 1)]
    for j in range(1, p + 1):
        saved = np.zeros(u.shape[0])
        for r in range(j):
            # The denominator is a knot difference of a non-empty span's neighbourhood: > 0.
            temp = values[r] / (right[r + 1] + left[j - r])
            values[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        values[j] = saved
    return values.T


def roughness_matrix(knots: np.ndarray, degree: int = 3) -> np.ndarray:
    """The exact Gram matrix G[a, b] = integral of B_a''(u) B_b''(u) over the knot range.

    J2 = tr(P^T G P) = integral of ||s''(u)||^2 du for control points P. The second derivatives
    are polynomials of degree p - 2 on each span, so Gauss-Legendre quadrature with p points a
    span integrates their products exactly (the paper's App. B matrices, derived rather than
    transcribed).

    Returns:
        Shape (N + 1, N + 1), symmetric positive semidefinite, banded with half-bandwidth p.
    """
    p = degree
    n_control_points = len(knots) - p - 1
    gram = np.zeros((n_control_points, n_control_points))
    if p < 2:
        return gram
    nodes, weights = np.polynomial.legendre.leggauss(p)
    starts, ends = knots[p:n_control_points], knots[p + 1 : n_control_points + 1]
    keep = ends > starts
    starts, ends = starts[keep], ends[keep]
    half = 0.5 * (ends - starts)
    u = (0.5 * (ends + starts))[:, None] + half[:, None] * nodes[None, :]
    w = (half[:, None] * weights[None, :]).ravel()
    spans, values = basis_functions(knots, u.ravel(), p, derivatives=2)
    second = values[2]
    for a in range(p + 1):
        for b in range(p + 1):
            np.add.at(gram, (spans - p + a, spans - p + b), w * second[:, a] * second[:, b])
    return gram


@dataclass(frozen=True)
class BSpline:
    """A B-spline curve s(u) = sum_j p_j B_j(u) on clamped uniform knots over u in [0, 1].

    Attributes:
        control_points: Shape (N + 1, d), the control points p_j.
        degree: p (3 for the cubic splines of paper 000).
    """

    control_points: np.ndarray
    degree: int = 3

    def __post_init__(self) -> None:
        points = np.asarray(self.control_points, dtype=float)
        if points.ndim != 2:
            raise InvalidParameterError(f"control_points must have shape (N + 1, d), got shape {points.shape}")
        clamped_uniform_knots(points.shape[0], self.degree)  # validates the count
        object.__setattr__(self, "control_points", points)

    @property
    def knots(self) -> np.ndarray:
        """Shape (N + p + 2,), the clamped uniform knot vector."""
        return clamped_uniform_knots(self.n_control_points, self.degree)

    @property
    def n_control_points(self) -> int:
        """N + 1."""
        return self.control_points.shape[0]

    def evaluate(self, u: np.ndarray, derivative: int = 0) -> np.ndarray:
        """s(u) or its derivative with respect to u.

        Args:
            u: Shape (k,), parameters in [0, 1] (clipped).
            derivative: 0 for the position, 1, 2 or 3 for d^r s / du^r.

        Returns:
            Shape (k, d).
        """
        u = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0.0, 1.0)
        if derivative > self.degree:
            return np.zeros((u.shape[0], self.control_points.shape[1]))
        spans, values = basis_functions(self.knots, u, self.degree, derivatives=derivative)
        return _combine(spans, values[derivative], self.control_points, self.degree)

    def evaluate_derivatives(self, u: np.ndarray, order: int) -> list[np.ndarray]:
        """[s(u), s'(u), ..., s^(order)(u)] from one evaluation of the basis (cheaper than ``order + 1`` calls).

        Args:
            u: Shape (k,), parameters in [0, 1] (clipped).
            order: the highest derivative, 0..degree.

        Returns:
            ``order + 1`` arrays of shape (k, d).
        """
        u = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0.0, 1.0)
        order = min(order, self.degree)
        spans, values = basis_functions(self.knots, u, self.degree, derivatives=order)
        return [_combine(spans, values[r], self.control_points, self.degree) for r in range(order + 1)]

    def roughness(self) -> float:
        """J2 = integral over u in [0, 1] of ||s''(u)||^2, computed exactly."""
        gram = roughness_matrix(self.knots, self.degree)
        return float(np.einsum("ad,ab,bd->", self.control_points, gram, self.control_points))


def _combine(spans: np.ndarray, values: np.ndarray, points: np.ndarray, degree: int) -> np.ndarray:
    out = np.zeros((spans.shape[0], points.shape[1]))
    for a in range(degree + 1):
        out += values[:, a : a + 1] * points[spans - degree + a]
    return out
