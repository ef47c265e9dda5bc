"""Tolerances from stiffness and the constraint measures."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import DemonstrationError, InvalidParameterError
from app.splines import ConstraintType, constraint_type, cylinder_frames, tolerance_from_stiffness, violation_ratios


def test_stiffer_hand_gives_tighter_tube():
    """sigma = 1 gives rho_min, sigma = 0 gives rho_max, and rho falls as sigma rises."""
    sigma = np.linspace(0, 1, 11)
    rho = tolerance_from_stiffness(sigma, 0.005, 0.025)
    assert rho[0] == pytest.approx(0.025) and rho[-1] == pytest.approx(0.005)
    assert np.all(np.diff(rho) < 0)


@given(st.floats(-8, 8).filter(lambda s: abs(s) > 1e-3))
@settings(max_examples=50, deadline=None)
def test_nonlinear_map_is_monotone_with_the_same_ends(shape):
    """The one-parameter nonlinear map keeps rho(0) = rho_max, rho(1) = rho_min and is decreasing."""
    sigma = np.linspace(0, 1, 101)
    rho = tolerance_from_stiffness(sigma, 0.005, 0.025, shape)
    assert rho[0] == pytest.approx(0.025) and rho[-1] == pytest.approx(0.005)
    assert np.all(np.diff(rho) < 0)


@pytest.mark.parametrize(
    ("rho_min", "rho_max", "message"),
    [
        (0.03, 0.025, "must not be larger than rho_max"),
        (0.0, 0.025, "rho_min must be a finite number > 0"),
        (-1.0, 0.025, "rho_min must be a finite number > 0"),
        (0.005, float("nan"), "rho_max must be a finite number > 0"),
    ],
)
def test_bad_tolerance_limits(rho_min, rho_max, message):
    """Invalid limits raise the project's error, saying what is valid."""
    with pytest.raises(InvalidParameterError, match=message):
        tolerance_from_stiffness(np.zeros(3), rho_min, rho_max)


def test_unknown_constraint_lists_the_valid_ones():
    """An unknown constraint name names box, ball and cylinder."""
    with pytest.raises(InvalidParameterError, match="box, ball, cylinder"):
        constraint_type("cube")
    assert constraint_type(" Ball ") is ConstraintType.BALL


def test_cylinder_frames_are_rotations_aligned_with_the_steps():
    """R_j is orthonormal, right-handed, and its first row is the step direction (eq. 14)."""
    rng = np.random.default_rng(0)
    q = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    frames = cylinder_frames(q)
    R = frames.transpose(1, 0, 2)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    steps = np.diff(q, axis=0)
    np.testing.assert_allclose(frames[0, :-1], steps / np.linalg.norm(steps, axis=1, keepdims=True), atol=1e-12)


def test_pauses_take_the_nearest_moving_tangent():
    """Zero-length steps take the tangent of the nearest non-zero step."""
    q = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 0], [1, 2, 0]], float)
    tangents = cylinder_frames(q)[0]
    np.testing.assert_allclose(tangents[1], [1, 0, 0])  # step 1 is a pause, step 0 is nearest
    np.testing.assert_allclose(tangents[3], [0, 1, 0])  # step 3 is a pause, step 4 is nearest
    with pytest.raises(DemonstrationError, match="never moves"):
        cylinder_frames(np.zeros((5, 3)))


def test_ratios_measure_each_constraint_its_own_way():
    """Box uses the largest axis, ball the norm, cylinder the larger of axial and radial parts."""
    q = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float)
    dev = np.array([[0.3, 0.4, 0.0]] * 3)
    rho = np.full(3, 1.0)
    np.testing.assert_allclose(violation_ratios(dev, rho, ConstraintType.BOX), 0.4)
    np.testing.assert_allclose(violation_ratios(dev, rho, ConstraintType.BALL), 0.5)
    np.testing.assert_allclose(violation_ratios(dev, rho, ConstraintType.CYLINDER, cylinder_frames(q)), 0.4)
    per_axis = np.array([[1.0, 0.5, 1.0]] * 3)
    np.testing.assert_allclose(violation_ratios(dev, per_axis, ConstraintType.BOX), 0.8)
