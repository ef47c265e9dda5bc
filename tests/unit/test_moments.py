"""Binned power sums give the normal equations of every N (app.splines.moments).

The reference is independent: B^T W B and B^T W q built from scipy's B-spline design matrix.
"""

import numpy as np
import pytest
import scipy.interpolate

from app.splines import ConstraintType, FitCache, SampleConstraints, clamped_uniform_knots, paper_control_points
from app.splines.moments import BinnedMoments
from tests.conftest import lsq_deviations, wavy_samples


def _reference(u, w, q, n_control_points):
    """Upper banded B^T W B, shape (4, N + 1), and B^T W q from scipy's design matrix."""
    B = scipy.interpolate.BSpline.design_matrix(u, clamped_uniform_knots(n_control_points), 3).toarray()
    normal = B.T @ (w[:, None] * B)
    band = np.zeros((4, n_control_points))
    for offset in range(4):
        band[3 - offset, offset:] = np.diagonal(normal, offset)
    return band, B.T @ (w[:, None] * q)


def _assert_matches_reference(u, w, q, bins, n_control_points, relative):
    """The binned normal equations equal the design matrix's to ``relative`` of their largest entry."""
    band, rhs = BinnedMoments(u, w, q, bins).normal_equations(n_control_points)
    ref_band, ref_rhs = _reference(u, w, q, n_control_points)
    np.testing.assert_allclose(band, ref_band, rtol=0, atol=relative * np.abs(ref_band).max())
    np.testing.assert_allclose(rhs, ref_rhs, rtol=0, atol=relative * np.abs(ref_rhs).max())


def _awkward_samples(n, seed):
    """Irregular u with a pause (repeated values), samples exactly on knots and at u = 1, random weights."""
    rng = np.random.default_rng(seed)
    u = np.sort(np.r_[rng.uniform(0, 1, n - 40), np.full(20, 0.37), np.linspace(0, 1, 11), [0.0, 1.0] * 4][: n + 8])
    u[0], u[-1] = 0.0, 1.0
    q = np.c_[np.sin(5 * u), np.cos(3 * u), u**2] + 1e-3 * rng.normal(size=(len(u), 3))
    return u, rng.uniform(0.2, 3.0, len(u)), q


@pytest.mark.parametrize("bins", [4, 64, 1024])
@pytest.mark.parametrize("n_control_points", [8, 9, 13, 40, 203])
def test_binned_normal_equations_equal_the_design_matrix_products(bins, n_control_points):
    """Every N and every binning (a few bins cut by every knot, many whole bins) gives B^T W B and
    B^T W q to rounding, end spans and knots hit exactly included."""
    u, w, q = _awkward_samples(3000, seed=n_control_points)
    _assert_matches_reference(u, w, q, bins, n_control_points, 1e-11)


def test_fewer_than_eight_control_points_are_refused():
    u, q = wavy_samples(50)
    with pytest.raises(ValueError, match="at least 8 control points"):
        BinnedMoments(u, np.ones(len(u)), q, 16).normal_equations(7)


def _brute_force_n(u, q, rho, kind, frames):
    """The first N + 1 whose end-interpolating least-squares spline (scipy design matrix) meets every sample."""
    constraints = SampleConstraints(rho, kind, frames)
    for n_cp in range(4, len(u) + 1):
        if constraints.ratios(lsq_deviations(u, q, n_cp)).max() <= 1.0:
            return n_cp
    return None


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_search_with_sample_constraints_equals_a_brute_force_scan(kind):
    """The staged checks (witnesses, a coarse subset, a sparse subset, every sample) and the binned
    normal equations return the brute-force first feasible N, also on a cache reused with new tolerances."""
    from app.splines import cylinder_frames

    u, q = wavy_samples(1500, seed=7, noise=1e-3)
    frames = cylinder_frames(q) if kind is ConstraintType.CYLINDER else None
    cache = FitCache(u, q, np.ones(len(u)))
    rng = np.random.default_rng(1)
    for scale in (0.0045, 0.004, 0.0043):  # N + 1 from about 15 to about 130
        rho = scale * rng.uniform(0.9, 1.1, len(u))
        expected = _brute_force_n(u, q, rho, kind, frames)
        found = paper_control_points(cache, SampleConstraints(rho, kind, frames), str)
        assert found.n_control_points == expected


def test_bins_wider_than_a_span_keep_their_accuracy():
    """Bursts of samples (a bin's samples inside one span, far from the bin's left edge) with many
    more spans than bins: the shift to the span's parameter must not cancel."""
    rng = np.random.default_rng(0)
    u = np.sort(np.r_[0.0, 1.0, rng.uniform(0.2, 0.2001, 1000), rng.uniform(0.7, 0.7001, 998)])
    w, q = np.ones(len(u)), np.c_[np.sin(3 * u), np.cos(2 * u), u]
    for n_control_points in (100, 1000, 1999):
        _assert_matches_reference(u, w, q, 64, n_control_points, 1e-12)
