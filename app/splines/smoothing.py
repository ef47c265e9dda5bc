"""Smoothing B-splines with fixed end points, paper 000 eq. (5), (9), (23).

For a fixed number of control points the cost
    J(P) = sum_j w_j ||s(u_j) - q_j||^2 + lambda * integral ||s''(u)||^2 du
is a quadratic in the internal control points p_1..p_{N-1} (p_0 = q_0 and p_N = q_n are fixed so
that the first and last samples are interpolated exactly). Its Hessian is banded (half-bandwidth
p), so the closed form (23) is a banded Cholesky solve, linear in the number of samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from app.errors import InvalidParameterError
from app.metrics import approximation_error
from app.splines.bspline import BSpline, basis_functions, clamped_uniform_knots, roughness_matrix

__all__ = ["SplineFitProblem", "smoothing_spline"]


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
    basis: np.ndarray = field(init=False, repr=False)
    design: sp.csr_matrix = field(init=False, repr=False)
    _normal_band: np.ndarray = field(init=False, repr=False)
    _moment: np.ndarray = field(init=False, repr=False)
    _gram: np.ndarray | None = field(init=False, repr=False, default=None)
    memo: dict = field(init=False, repr=False, default_factory=dict)  # derived data, per lambda

    def __post_init__(self) -> None:
        p = self.degree
        knots = clamped_uniform_knots(self.n_control_points, p)
        self.spans, values = basis_functions(knots, self.u, p)
        self.basis = values[0]
        n_cp = self.n_control_points
        # Upper banded storage of B^T W B: band[p + i - j, j] = (B^T W B)[i, j] for i <= j.
        band = np.zeros((p + 1, n_cp))
        first = self.spans - p
        for a in range(p + 1):
            wa = self.weights * self.basis[:, a]
            for b in range(a, p + 1):
                band[p - (b - a)] += np.bincount(first + b, wa * self.basis[:, b], minlength=n_cp)
        self._normal_band = band
        columns = (first[:, None] + np.arange(p + 1)).ravel()
        indptr = np.arange(0, (p + 1) * len(first) + 1, p + 1)
        # The design matrix B, shape (n + 1, N + 1): one row of p + 1 basis values per sample.
        self.design = sp.csr_matrix((self.basis.ravel(), columns, indptr), shape=(len(first), n_cp))
        moment = self.design.T @ (self.weights[:, None] * self.points)
        self._moment = moment

    @property
    def gram(self) -> np.ndarray:
        """Shape (N + 1, N + 1), the exact roughness Gram matrix (J2 = tr(P^T G P))."""
        if self._gram is None:
            self._gram = roughness_matrix(clamped_uniform_knots(self.n_control_points, self.degree), self.degree)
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
