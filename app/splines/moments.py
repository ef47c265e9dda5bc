"""The normal equations of every N from one pass over the samples: binned power sums.

On clamped uniform cubic knots the four basis functions of a knot span are fixed cubic
polynomials of the span's local parameter t (the uniform ones on every inner span, four other
fixed sets on the two spans at each end), so the span's share of B^T W B and B^T W q is a fixed
combination of the power sums sum_j w_j t_j^m (m <= 6) and sum_j w_j q_j t_j^m (m <= 3).

The samples are sorted into G fine bins of u once, and each bin keeps its power sums in its own
local parameter s (u = (u_first + s) / G, u_first the bin's first sample). For a given N, a bin
that lies inside one knot span has t = delta + r s with r = (N - 2) / G, so its power sums in t
follow from its own by the binomial theorem (delta, the first sample's t, is in [0, 1] and r s is
at most 1, whatever r, so nothing cancels); only the samples of the
few bins that a knot cuts are summed one by one. One N then costs O(G + N n / G) instead of
O(n): at 57,000 samples and N = 200, a few thousand samples instead of 57,000.
"""

from __future__ import annotations

import functools
from math import comb

import numpy as np

from app.splines.bspline import basis_functions, clamped_uniform_knots

__all__ = ["BinnedMoments", "span_polynomials"]

_DEGREE = 3
_POWERS = 2 * _DEGREE + 1  # t^0 .. t^6 for the products of two cubics
_PAIRS = [(a, b) for a in range(_DEGREE + 1) for b in range(a, _DEGREE + 1)]


@functools.lru_cache(maxsize=1)
def span_polynomials() -> tuple[np.ndarray, np.ndarray]:
    """The cubic basis on clamped uniform knots as polynomials of the local parameter t.

    Returns:
        inner: Shape (4, 4), inner[a, k]: coefficient of t^k in B_(span + a)(t) on every span but
            the two at each end.
        ends: Shape (4, 4, 4), the same for the spans 0, 1, last - 1 and last.

    Both are independent of the number of spans when it is at least 5 (the knots seen by these
    spans are then the same up to scale); they are found once by interpolating the general
    recursion at a reference size.
    """
    n_spans = 9
    knots = clamped_uniform_knots(n_spans + _DEGREE, _DEGREE)
    t = np.linspace(0.1, 0.9, 7)
    vandermonde = np.vander(t, _DEGREE + 1, increasing=True)
    tables = []
    for span in range(n_spans):
        _, values = basis_functions(knots, (span + t) / n_spans, _DEGREE)
        coefficients, *_ = np.linalg.lstsq(vandermonde, values[0], rcond=None)  # (4 powers, 4 basis)
        tables.append(coefficients.T)
    inner = tables[n_spans // 2]
    ends = np.stack([tables[0], tables[1], tables[-2], tables[-1]])
    return inner, ends


def _products(table: np.ndarray) -> np.ndarray:
    """Shape (10, 7): B_a B_b = sum_m out[pair, m] t^m for the pairs a <= b."""
    return np.array([np.convolve(table[a], table[b]) for a, b in _PAIRS])


class BinnedMoments:
    """Power sums of one set of samples in G bins of u, for the normal equations of any N.

    Args:
        u: Shape (n + 1,), sorted sample parameters in [0, 1].
        weights: Shape (n + 1,), w_j.
        points: Shape (n + 1, d), q_j.
        bins: G.
    """

    def __init__(self, u: np.ndarray, weights: np.ndarray, points: np.ndarray, bins: int) -> None:
        self.u, self.weights, self.points = u, weights, points
        self.bins = bins
        scaled = u * bins
        self.bin_of = np.clip(scaled.astype(np.int64), 0, bins - 1)
        self.starts = np.searchsorted(self.bin_of, np.arange(bins + 1))
        occupied = np.flatnonzero(self.starts[1:] > self.starts[:-1])
        self.occupied = occupied
        self.first = self.starts[occupied]
        self.last = self.starts[occupied + 1] - 1
        # Each bin's power sums about its own first sample (s in [0, 1)), so that for a bin inside one
        # knot span t = delta + r s has delta = t of that first sample in [0, 1] and r s <= 1 for any r.
        self.origin = scaled[self.first]
        s = scaled - scaled[self.starts[self.bin_of]]
        dim = points.shape[1]
        rows = np.empty((_POWERS + (_DEGREE + 1) * dim, u.shape[0]))
        _power_rows(s, weights, points, rows)
        sums = np.add.reduceat(rows, self.first, axis=1)
        self.power = sums[:_POWERS]  # (7, bins occupied): sum w s^m
        self.moment = sums[_POWERS:]  # (4 d, bins occupied): sum w q_c s^k at row 4 c + k
        inner, ends = span_polynomials()
        self._inner, self._ends = inner, ends
        self._inner_products = _products(inner)
        self._end_products = np.stack([_products(e) for e in ends])

    @staticmethod
    def applies(u: np.ndarray, degree: int) -> bool:
        """Whether binned power sums give these samples' normal equations: cubic, sorted u, n > 1
        (and, for a given N, at least 8 control points: :meth:`normal_equations`)."""
        return degree == _DEGREE and u.shape[0] > 1 and bool(np.all(np.diff(u) >= 0))

    @classmethod
    def of(cls, u: np.ndarray, weights: np.ndarray, points: np.ndarray) -> BinnedMoments:
        """The binning for these samples: G near sqrt(64 n) balances the bins' work (O(G)) against the
        samples of cut bins (O(N n / G)) for N up to a few hundred, and no fewer than about 25
        samples per bin keep a bin's work below its samples' (measured on this project's machines)."""
        n = max(u.shape[0], 1)
        bins = 2 ** int(np.round(np.log2(max(1.0, min(np.sqrt(64.0 * n), n / 25.0)))))
        return cls(u, weights, points, bins)

    def normal_equations(self, n_control_points: int) -> tuple[np.ndarray, np.ndarray]:
        """B^T W B in upper banded storage, shape (4, N + 1), and B^T W q, shape (N + 1, d).

        Needs N + 1 >= 8 (at least 5 spans)."""
        n_cp = n_control_points
        n_spans = n_cp - _DEGREE
        if n_spans < 5:
            raise ValueError("binned normal equations need at least 8 control points")
        u, dim = self.u, self.points.shape[1]
        # The span of a bin's first and last sample, by the same rule as basis_rows.
        span_first = np.minimum((u[self.first] * n_spans).astype(np.int64), n_spans - 1)
        span_last = np.minimum((u[self.last] * n_spans).astype(np.int64), n_spans - 1)
        whole = span_first == span_last
        power = np.zeros((n_spans, _POWERS))
        moment = np.zeros((n_spans, dim, _DEGREE + 1))
        if whole.any():
            span = span_first[whole]
            r = n_spans / self.bins
            delta = self.origin[whole] * r - span  # t at the bin's first sample, in [0, 1]
            t_power = _shifted(self.power[:, whole], delta, r, _POWERS)  # (7, bins)
            t_moment = _shifted(self.moment[:, whole], delta, r, _DEGREE + 1)  # (4 d, bins)
            starts = np.flatnonzero(np.r_[True, span[1:] != span[:-1]])
            present = span[starts]
            power[present] += np.add.reduceat(t_power, starts, axis=1).T
            moment[present] += np.add.reduceat(t_moment, starts, axis=1).T.reshape(-1, dim, _DEGREE + 1)
        if not whole.all():
            cut = np.zeros(self.bins, dtype=bool)
            cut[self.occupied[~whole]] = True
            samples = np.flatnonzero(cut[self.bin_of])
            local = u[samples] * n_spans
            index = np.minimum(local.astype(np.int64), n_spans - 1)
            rows = np.empty((_POWERS + (_DEGREE + 1) * dim, samples.shape[0]))
            _power_rows(local - index, self.weights[samples], self.points[samples], rows)
            starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])
            present = index[starts]
            sums = np.add.reduceat(rows, starts, axis=1)
            power[present] += sums[:_POWERS].T
            moment[present] += sums[_POWERS:].T.reshape(-1, dim, _DEGREE + 1)
        # Per span: pair sums P @ T and basis moments C @ (sum w q t^k).
        pair = power @ self._inner_products.T  # (spans, 10)
        basis_moment = np.einsum("ak,sck->sac", self._inner, moment)  # (spans, 4, d)
        for e, s in enumerate((0, 1, n_spans - 2, n_spans - 1)):
            pair[s] = self._end_products[e] @ power[s]
            basis_moment[s] = np.einsum("ak,ck->ac", self._ends[e], moment[s])
        band = np.zeros((_DEGREE + 1, n_cp))
        columns = np.arange(n_spans)
        for k, (a, b) in enumerate(_PAIRS):
            band[_DEGREE - (b - a), columns + b] += pair[:, k]
        rhs = np.zeros((n_cp, dim))
        for a in range(_DEGREE + 1):
            rhs[a : a + n_spans] += basis_moment[:, a]
        return band, rhs


def _shifted(sums: np.ndarray, delta: np.ndarray, r: float, m: int) -> np.ndarray:
    """Power sums in t = delta + r s from power sums in s, by the binomial theorem.

    Args:
        sums: Shape (k * m, bins): k blocks of m rows sum w s^i (i < m), one block per quantity.
        delta: Shape (bins,).
        r: the scale.
        m: the rows of one block.

    Returns:
        The same shape: sum w t^i.
    """
    blocks = sums.reshape(-1, m, sums.shape[1]) * (r ** np.arange(m))[:, None]
    out = blocks.copy()
    delta_power = delta.copy()
    for j in range(1, m):  # the terms binom(k, k - j) delta^j (r s)^(k - j)
        for k in range(j, m):
            out[:, k] += comb(k, j) * delta_power * blocks[:, k - j]
        delta_power = delta_power * delta
    return out.reshape(sums.shape)


def _power_rows(t: np.ndarray, weights: np.ndarray, points: np.ndarray, rows: np.ndarray) -> None:
    """rows[m] = w t^m (m <= 6), then rows[7 + 4 c + k] = w q_c t^k (k <= 3)."""
    rows[0] = weights
    for m in range(1, _POWERS):
        np.multiply(rows[m - 1], t, out=rows[m])
    for c in range(points.shape[1]):
        for k in range(_DEGREE + 1):
            np.multiply(rows[k], points[:, c], out=rows[_POWERS + (_DEGREE + 1) * c + k])
