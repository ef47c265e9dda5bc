"""Tolerances from stiffness and the constraint measures."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import DemonstrationError, InvalidParameterError
from app.splines import (
    STILL_M,
    ConstraintType,
    OptimizationConfig,
    constraint_type,
    cylinder_frames,
    frames_from_tangents,
    never_moves,
    optimize_demonstration,
    tolerance_from_stiffness,
    violation_ratios,
)

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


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


def test_a_hand_held_still_never_moves_however_the_rounding_goes():
    """A take of a hand held still differs by rounding only (1e-20 m, as a saved take does): no tangent.

    Any step of a nanometre or more is motion; below it the tangent would be the direction of noise.
    """
    rng = np.random.default_rng(4)
    still = np.tile([0.3069, -2.705e-16, 0.4869], (120, 1)) + 1e-20 * rng.normal(size=(120, 3))
    assert never_moves(still) and never_moves(still[:1])
    with pytest.raises(DemonstrationError, match="never moves"):
        cylinder_frames(still)
    moved = still.copy()
    moved[60:, 0] += 2 * STILL_M  # one step of two nanometres: a tangent along x
    assert not never_moves(moved)
    np.testing.assert_allclose(cylinder_frames(moved)[0], np.tile([1.0, 0, 0], (120, 1)), atol=1e-9)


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


def test_frame_normals_follow_the_papers_rule():
    """n_j is the normalized largest of t x i, t x j, t x k (eq. 14-15), b_j = t_j x n_j."""
    rng = np.random.default_rng(5)
    t = rng.normal(size=(200, 3))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    frames = frames_from_tangents(t)
    crosses = np.cross(t[:, None, :], np.eye(3)[None, :, :])
    best = crosses[np.arange(len(t)), np.argmax(np.linalg.norm(crosses, axis=2), axis=1)]
    np.testing.assert_allclose(frames[1], best / np.linalg.norm(best, axis=1, keepdims=True), atol=1e-12)
    np.testing.assert_allclose(frames[2], np.cross(t, frames[1]), atol=1e-12)


def test_cylinder_along_factor_scales_the_axial_part():
    """With along = F the axial deviation counts against F rho, the radial one against rho."""
    frames = frames_from_tangents(np.array([[1.0, 0, 0], [1.0, 0, 0]]))
    dev = np.array([[0.02, 0.0, 0.0], [0.0, 0.006, 0.008]])
    rho = np.array([0.01, 0.01])
    np.testing.assert_allclose(violation_ratios(dev, rho, ConstraintType.CYLINDER, frames, along=4.0), [0.5, 1.0])
    np.testing.assert_allclose(violation_ratios(dev, rho, ConstraintType.CYLINDER, frames), [2.0, 1.0])


def test_smooth_axis_follows_the_path_on_the_tremor_laden_sample():
    """On the shipped obstacle course (tremor of 1-3 mm at 8-12 Hz, a path weaving through gates) the
    smooth cylinder axis is within 10 degrees of the intended path's tangent at 80 % of the samples
    where the hand moves (95th percentile below 18 degrees: it rounds the weave's tightest turns); the
    paper's raw-step axis is within 10 degrees at under half as many and more than 45 degrees off at
    over 15 % of all samples. The intended path is regenerated from the seed that made the sample.
    (The figures were checked independently: the plan's analytic tangent and scipy's least-squares
    spline at the stage-1 N give 88 % moving, 83 % within 10 degrees, 16 degrees, 18 %.)"""
    from app.io import read_demonstration
    from app.synthetic import obstacle_course

    demo = read_demonstration(RECORDINGS / "obstacle_course_synthetic.csv")
    result = optimize_demonstration(demo, OptimizationConfig(constraint="cylinder"))
    smooth = result.position.frames[0]
    plan = obstacle_course(n_samples=60001, duration=60.0, seed=0)  # recordings/make_samples.py
    velocity = np.gradient(plan.ideal, plan.t, axis=0)
    speed = np.linalg.norm(velocity, axis=1)
    nearest = np.empty(demo.n_samples, dtype=int)
    for j, (t, p) in enumerate(zip(demo.t, demo.position, strict=True)):  # the robot lags the hand a little
        lo, hi = np.searchsorted(plan.t, [t - 0.3, t + 0.3])
        nearest[j] = lo + int(np.argmin(np.linalg.norm(plan.ideal[lo:hi] - p, axis=1)))
    tangent = velocity[nearest] / np.maximum(speed[nearest], 1e-12)[:, None]
    moving = speed[nearest] > 0.2 * np.median(speed[speed > 1e-4])

    def degrees(axis):
        return np.degrees(np.arccos(np.clip(np.abs(np.sum(axis * tangent, axis=1)), 0.0, 1.0)))

    assert moving.mean() > 0.85
    smooth_angle = degrees(smooth)[moving]
    assert np.mean(smooth_angle <= 10.0) >= 0.8 and np.percentile(smooth_angle, 95) <= 18.0
    raw = degrees(cylinder_frames(demo.position)[0])
    assert np.mean(raw[moving] <= 10.0) < 0.5 * np.mean(smooth_angle <= 10.0)
    assert np.mean(raw > 45.0) > 0.15
