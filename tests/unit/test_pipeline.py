"""The whole optimization of a demonstration, and its input checks."""

import numpy as np
import pytest

from app.errors import DemonstrationError, InvalidParameterError
from app.splines import ConstraintType, Demonstration, OptimizationConfig, TrajectoryOptimizer, optimize_demonstration
from app.synthetic import tilted_welding


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_result_is_feasible_and_ends_are_exact(course_demo, kind):
    """Every sample inside its tolerance, first and last sample interpolated exactly."""
    result = optimize_demonstration(course_demo, OptimizationConfig(constraint=kind))
    assert result.position.max_violation_ratio <= 1 + 1e-6
    assert result.position.ratios.max() <= 1 + 1e-6
    ends = result.position.spline.evaluate(np.array([0.0, 1.0]))
    np.testing.assert_allclose(ends, course_demo.position[[0, -1]], atol=1e-12)


def test_live_rerun_reuses_fits_and_matches_a_fresh_run(course_demo):
    """Changing only the limits on a kept optimizer gives the same spline as a fresh optimizer."""
    optimizer = TrajectoryOptimizer()
    optimizer.optimize(course_demo)
    config = OptimizationConfig(rho_min=0.006, rho_max=0.02)
    warm = optimizer.optimize(course_demo, config)
    cold = optimize_demonstration(course_demo, config)
    np.testing.assert_allclose(warm.position.spline.control_points, cold.position.spline.control_points, atol=1e-9)


def test_stiffer_zones_stay_closer_to_the_demonstration(course_demo):
    """Deviation in the stiff (rho_min) zones is bounded by rho_min, elsewhere it may be larger."""
    result = optimize_demonstration(course_demo)
    dev = np.linalg.norm(result.position.spline.evaluate(course_demo.u) - course_demo.position, axis=1)
    stiff = course_demo.stiffness > 0.99
    assert dev[stiff].max() <= 0.005 * (1 + 1e-6) * np.sqrt(2)  # cylinder: axial and radial each <= rho
    assert dev[~stiff].max() > 0.005


def test_optimized_trajectory_is_smoother_than_the_demonstration(course_demo):
    """Peak acceleration and jerk MAV drop (paper 000 Table II, Fig. 21)."""
    metrics = optimize_demonstration(course_demo).motion_metrics()
    assert metrics["optimized"]["peak_acceleration"] < 0.5 * metrics["demonstration"]["peak_acceleration"]
    assert metrics["optimized"]["jerk_mav"] < 0.1 * metrics["demonstration"]["jerk_mav"]


def test_orientation_stays_within_its_tolerance_and_exports_unit_quaternions():
    """Rotation-vector spline meets the per-axis box; exported quaternions are unit and close to the samples."""
    w = tilted_welding(n_samples=1500, duration=15.0, seed=2)
    demo = Demonstration(w.t, w.position, w.quaternion, w.stiffness)
    result = optimize_demonstration(demo)
    orientation = result.orientation
    assert orientation is not None and orientation.result.max_violation_ratio <= 1 + 1e-6
    columns = result.sample()
    quat = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]]
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)
    # Angle between exported and demonstrated orientation <= sqrt(3) * rho_max_rot (box per axis).
    angle = 2 * np.arccos(np.clip(np.abs(np.sum(quat * demo.quaternion, axis=1)), 0, 1))
    assert angle.max() <= np.sqrt(3) * np.deg2rad(1.0) * 1.01


def test_angular_velocity_matches_finite_differences_of_the_quaternions():
    """Exported wx, wy, wz equal 2 * q_dot * conj(q) computed by finite differences."""
    w = tilted_welding(n_samples=1500, duration=15.0, seed=2)
    demo = Demonstration(w.t, w.position, w.quaternion, w.stiffness)
    result = optimize_demonstration(demo)
    t = np.linspace(1.0, 14.0, 50)
    h = 1e-5
    qp = result.sample(t + h)
    qm = result.sample(t - h)
    q0 = result.sample(t)

    def quat(c):
        return np.c_[c["qw"], c["qx"], c["qy"], c["qz"]]

    dq = (quat(qp) - quat(qm)) / (2 * h)
    q = quat(q0)
    # omega (world) = 2 * vector part of dq * conj(q)
    w0, v0 = dq[:, 0], dq[:, 1:]
    w1, v1 = q[:, 0], -q[:, 1:]
    vec = w0[:, None] * v1 + w1[:, None] * v0 + np.cross(v0, v1)
    omega = np.c_[q0["wx"], q0["wy"], q0["wz"]]
    np.testing.assert_allclose(omega, 2 * vec, atol=1e-6)


def test_sign_flipped_quaternions_give_the_same_orientation_spline():
    """q and -q are the same orientation: flipping rows does not change the result."""
    w = tilted_welding(n_samples=800, duration=8.0, seed=3)
    flipped = w.quaternion.copy()
    flipped[::3] *= -1
    a = optimize_demonstration(Demonstration(w.t, w.position, w.quaternion, w.stiffness))
    b = optimize_demonstration(Demonstration(w.t, w.position, flipped, w.stiffness))
    np.testing.assert_allclose(
        a.orientation.result.spline.control_points, b.orientation.result.spline.control_points, atol=1e-9
    )


def test_velocity_column_is_the_time_derivative_of_position(course_demo):
    """vx..az are d/dt of x..vz along the demonstration's timing (central differences)."""
    result = optimize_demonstration(course_demo)
    t = np.linspace(1.0, 19.0, 40)
    # A time on a knot sees the jerk jump there: the central difference of v is then off by
    # h |jerk jump| / 4 (6.9e-6 m/s^2 at t = 19 s for h = 1e-5 on this course), so h is small.
    h = 1e-6
    plus, minus, mid = result.sample(t + h), result.sample(t - h), result.sample(t)
    for pos, vel in (("x", "vx"), ("vy", "ay")):
        np.testing.assert_allclose(mid[vel], (plus[pos] - minus[pos]) / (2 * h), rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda t, p: Demonstration(t[:3], p[:3], stiffness=np.zeros(3)), "at least 4 samples"),
        (
            lambda t, p: Demonstration(
                t, np.where(np.arange(len(t))[:, None] == 5, np.nan, p), stiffness=np.zeros(len(t))
            ),
            "NaN or inf",
        ),
        (lambda t, p: Demonstration(np.r_[t[:5], t[4], t[6:]], p, stiffness=np.zeros(len(t))), "strictly increasing"),
        (lambda t, p: Demonstration(t, p, stiffness=np.full(len(t), 1.5)), r"in \[0, 1\]"),
        (lambda t, p: Demonstration(t, p, tolerance=np.zeros(len(t))), "tolerance must be > 0"),
    ],
)
def test_bad_demonstrations_are_refused_clearly(make, message):
    """Bad samples raise DemonstrationError with a message naming the problem."""
    t = np.linspace(0, 1, 20)
    p = np.c_[t, t**2, 0 * t]
    with pytest.raises(DemonstrationError, match=message):
        make(t, p)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rho_min": 0.03}, "must not be larger than rho_max"),
        ({"rho_min": -0.001}, r"rho_min must be in \[1e-05, 1\] m, got -0.001"),
        ({"rho_max": float("nan")}, r"rho_max must be a finite number in \[1e-05, 1\] m"),
        ({"lam": -1.0}, r"lambda must be in \[0, 1000\], got -1"),
        ({"lam": 1e308}, r"lambda must be in \[0, 1000\]"),
        ({"constraint": "sphere"}, "valid constraints are: box, ball, cylinder"),
        ({"rotation_constraint": "cylinder"}, "positions only"),
        ({"n_start": 2}, "n_start"),
    ],
)
def test_bad_parameters_are_refused_clearly(kwargs, message):
    """Bad configuration raises InvalidParameterError saying what is valid."""
    with pytest.raises(InvalidParameterError, match=message):
        OptimizationConfig(**kwargs)


def test_missing_stiffness_means_the_uniform_stiffness():
    """A plain t, x, y, z demonstration takes the uniform stiffness: rho = rho_max - (rho_max - rho_min) sigma."""
    t = np.linspace(0, 1, 40)
    demo = Demonstration(t, np.c_[t, t**2, 0 * t])
    assert demo.stiffness_source == "uniform"
    config = OptimizationConfig(rho_min=0.002, rho_max=0.01, uniform_stiffness=0.25)
    result = optimize_demonstration(demo, config)
    np.testing.assert_allclose(result.position.tolerance, 0.01 - 0.008 * 0.25, rtol=1e-12)
    assert result.position.feasible


def test_tolerance_column_is_used_directly():
    """A tolerance column bounds the deviation by those values."""
    t = np.linspace(0, 2, 400)
    rng = np.random.default_rng(0)
    p = np.c_[np.sin(3 * t), np.cos(2 * t), t] * 0.2 + 2e-3 * rng.normal(size=(400, 3))
    rho = np.where(t < 1, 0.002, 0.01)
    result = optimize_demonstration(Demonstration(t, p, tolerance=rho), OptimizationConfig(constraint="ball"))
    dev = np.linalg.norm(result.position.spline.evaluate(result.demonstration.u) - p, axis=1)
    assert np.all(dev <= rho * (1 + 1e-6))


def _corner_pause_demo(n=1500, seed=2):
    """A hand moving along x, stopping 3 s at a right-angle corner, then along y; tremor and one jerk."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 15.0, n)
    s = np.clip(t / 6.0, 0, 1)
    r = np.clip((t - 9.0) / 6.0, 0, 1)
    smooth = lambda x: x**3 * (10 - 15 * x + 6 * x**2)  # noqa: E731
    p = np.c_[0.3 * smooth(s), 0.3 * smooth(r), np.zeros(n)]
    p += 1.5e-3 * np.sin(2 * np.pi * 10 * t)[:, None] * rng.normal(size=3)
    p[(t > 7.0) & (t < 7.1)] += [0, 0, 7e-3]  # an involuntary jerk during the pause
    stiffness = np.where((t > 5.0) & (t < 10.0), 1.0, 0.2)  # careful at the corner
    return Demonstration(t, p, stiffness=stiffness)


@pytest.mark.parametrize("kind", list(ConstraintType))
def test_minimal_control_points_are_feasible_and_no_more_than_the_papers(course_demo, kind):
    """control_points = minimal: a feasible spline with <= Alg. 1's N + 1, the report naming both and
    carrying the metrics of both; the paper's spline is the default run's."""
    config = OptimizationConfig(constraint=kind, control_points="minimal")
    result = optimize_demonstration(course_demo, config)
    paper = optimize_demonstration(course_demo, OptimizationConfig(constraint=kind))
    report = result.report()
    assert report["n_control_points"] <= report["n_control_points_paper"] == paper.report()["n_control_points"]
    assert result.position.feasible and report["feasible"]
    assert report["paper"]["n_control_points"] == report["n_control_points_paper"]
    assert report["paper"]["J2"] == pytest.approx(paper.position.J2, rel=1e-9)
    assert set(report["metrics"]) == {"demonstration", "optimized", "paper"}
    assert paper.report()["n_control_points_paper"] == paper.report()["n_control_points"]


def test_minimal_needs_far_fewer_control_points_on_a_corner_with_a_pause():
    """With a corner, a pause and a jerk, the constrained problem is feasible with a fraction of Alg. 1's N."""
    result = optimize_demonstration(
        _corner_pause_demo(), OptimizationConfig(constraint="ball", control_points="minimal")
    )
    report = result.report()
    assert report["n_control_points"] < 0.7 * report["n_control_points_paper"]
    assert result.position.max_violation_ratio <= 1 + 1e-6


def test_per_axis_box_tolerances_and_weights_come_from_the_csv():
    """tolerance_x..z bound each axis under the box; weight scales J1 (eq. 5) and survives a round trip."""
    from app.io import demonstration_csv, parse_demonstration_csv

    demo = _corner_pause_demo(600)
    n = demo.n_samples
    axis = np.c_[np.full(n, 0.004), np.full(n, 0.008), np.full(n, 0.002)]
    weight = np.where(np.arange(n) < n // 2, 1.0, 4.0)
    text = demonstration_csv(Demonstration(demo.t, demo.position, axis_tolerance=axis, weight=weight))
    assert text.splitlines()[0] == "t,x,y,z,tolerance_x,tolerance_y,tolerance_z,weight"
    parsed = parse_demonstration_csv(text)
    np.testing.assert_array_equal(parsed.axis_tolerance, axis)
    np.testing.assert_array_equal(parsed.weight, weight)
    result = optimize_demonstration(parsed, OptimizationConfig(constraint="box"))
    dev = np.abs(result.position.spline.evaluate(parsed.u) - parsed.position)
    assert np.all(dev <= axis * (1 + 1e-6))
    assert np.any(dev[:, 2] > 0.99 * axis[:, 2])  # the tight axis is active
    fitted = result.position.spline.evaluate(parsed.u)
    assert result.position.J1 == pytest.approx(np.sum(weight * np.sum((fitted - parsed.position) ** 2, axis=1)))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,y,z,tolerance_x,tolerance_y\n0,0,0,0,1,1\n", "a per-axis tolerance needs all of tolerance_x"),
        ("t,x,y,z,weight\n0,0,0,0,1\n1,1,0,0,0\n2,2,0,0,1\n3,3,0,0,1\n", "weight must be > 0"),
        (
            "t,x,y,z,tolerance_x,tolerance_y,tolerance_z\n" + "".join(f"{k},{k},0,0,0.01,-1,0.01\n" for k in range(4)),
            "tolerance_y must be > 0 m",
        ),
    ],
)
def test_bad_axis_tolerances_and_weights_are_explained(text, message):
    from app.io import parse_demonstration_csv

    with pytest.raises(DemonstrationError, match=message):
        parse_demonstration_csv(text)


def test_tolerance_column_with_orientation_and_equal_limits_runs():
    """Regression: a tolerance column with orientation and rho_min = rho_max no longer fails on NaN stiffness."""
    w = tilted_welding(n_samples=400, duration=8.0, seed=1)
    rho = np.full(400, 0.01)
    demo = Demonstration(w.t, w.position, w.quaternion, tolerance=rho)
    result = optimize_demonstration(demo, OptimizationConfig(rho_min=0.01, rho_max=0.01))
    assert result.position.feasible and result.orientation.result.feasible


def test_paper_tangent_keeps_the_raw_difference(course_demo):
    """tangent = paper uses eq. (14)'s raw step; smooth differs from it."""
    from app.splines import cylinder_frames

    paper = optimize_demonstration(course_demo, OptimizationConfig(tangent="paper"))
    np.testing.assert_array_equal(paper.position.frames, cylinder_frames(course_demo.position))
    smooth = optimize_demonstration(course_demo, OptimizationConfig())
    assert not np.allclose(smooth.position.frames[0], paper.position.frames[0])
    assert smooth.position.feasible and paper.position.feasible
