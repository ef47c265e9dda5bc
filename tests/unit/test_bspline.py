"""B-spline basis, derivatives and the exact roughness J2."""

import numpy as np
import pytest
import scipy.integrate
import scipy.interpolate

from app.errors import InvalidParameterError
from app.splines import BSpline, basis_functions, clamped_uniform_knots


@pytest.mark.parametrize("n_control_points", [4, 5, 7, 8, 9, 13, 40])
def test_basis_matches_scipy_reference(n_control_points):
    """Values and derivatives 1-3 equal scipy's independent de Boor evaluation."""
    rng = np.random.default_rng(n_control_points)
    points = rng.normal(size=(n_control_points, 3))
    spline = BSpline(points)
    reference = scipy.interpolate.BSpline(spline.knots, points, 3)
    u = np.concatenate([np.linspace(0, 1, 777), spline.knots])
    for r in range(4):
        np.testing.assert_allclose(spline.evaluate(u, r), reference(u, nu=r), rtol=1e-10, atol=1e-9)


def test_partition_of_unity_and_nonnegativity():
    """The basis functions are >= 0 and sum to one everywhere."""
    knots = clamped_uniform_knots(11)
    u = np.random.default_rng(0).random(5000)
    _, values = basis_functions(knots, np.sort(u))
    assert values.min() >= -1e-15
    np.testing.assert_allclose(values[0].sum(axis=1), 1.0, atol=1e-13)


def test_derivatives_agree_with_finite_differences():
    """s', s'' and s''' match central differences of the lower derivative."""
    spline = BSpline(np.random.default_rng(1).normal(size=(9, 2)))
    u = np.linspace(0.05, 0.95, 91) + 1.23e-3  # away from the knots, where s''' jumps
    h = 1e-6
    for r in range(3):
        fd = (spline.evaluate(u + h, r) - spline.evaluate(u - h, r)) / (2 * h)
        np.testing.assert_allclose(spline.evaluate(u, r + 1), fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("n_control_points", [4, 6, 10, 31])
def test_roughness_equals_quadrature(n_control_points):
    """J2 from the Gram matrix equals adaptive quadrature of ||s''||^2 to 1e-9 relative."""
    points = np.random.default_rng(n_control_points).normal(size=(n_control_points, 3))
    spline = BSpline(points)
    knots = spline.knots
    reference = scipy.interpolate.BSpline(knots, points, 3)
    breaks = np.unique(knots)
    total = sum(
        scipy.integrate.quad(lambda x: float(np.sum(reference(x, nu=2) ** 2)), a, b, epsabs=0, epsrel=1e-13)[0]
        for a, b in zip(breaks[:-1], breaks[1:], strict=True)
    )
    assert spline.roughness() == pytest.approx(total, rel=1e-9)


def test_clamped_spline_interpolates_end_control_points():
    """s(0) is the first control point and s(1) the last."""
    points = np.random.default_rng(2).normal(size=(7, 3))
    spline = BSpline(points)
    np.testing.assert_allclose(spline.evaluate(np.array([0.0, 1.0])), points[[0, -1]], atol=1e-14)


def test_uniform_interior_knots():
    """Interior knots are j / (N - p + 1), with p + 1 repeated end knots (App. A)."""
    knots = clamped_uniform_knots(8)
    np.testing.assert_allclose(knots, [0, 0, 0, 0, 0.2, 0.4, 0.6, 0.8, 1, 1, 1, 1])


def test_too_few_control_points_is_refused():
    """Fewer than p + 1 control points raise the project's error."""
    with pytest.raises(InvalidParameterError, match="at least 4 control points"):
        clamped_uniform_knots(3)
