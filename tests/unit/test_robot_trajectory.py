"""Robot-ready trajectories: limit table and ratios, minimum-norm IK, time laws, placement, reach."""

import io

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import RECORDINGS

from app.errors import InvalidParameterError
from app.io import read_demonstration, trajectory_csv
from app.robot import (
    LIMIT_KEYS,
    PANDA_HOME,
    PANDA_LIMITS,
    ExportConfig,
    PandaModel,
    Placement,
    damped_least_squares_path,
    follow_path,
    limit_ratios,
    robot_trajectory,
    self_motion,
    start_configuration,
)
from app.splines import optimize_demonstration

SAMPLES = ["obstacle_course_synthetic", "tilted_welding_synthetic"]
RETIMED = ["scaled", "time-optimal", "constant-speed"]


@pytest.fixture(scope="module")
def model():
    return PandaModel()


@pytest.fixture(scope="module")
def results():
    return {name: optimize_demonstration(read_demonstration(RECORDINGS / f"{name}.csv")) for name in SAMPLES}


def _tool_poses(model, result):
    """Tool positions and rotations of the optimized path at the demonstration's samples."""
    columns = result.sample()
    positions = np.c_[columns["x"], columns["y"], columns["z"]]
    if "qw" in columns:
        rotations = Rotation.from_quat(np.c_[columns["qx"], columns["qy"], columns["qz"], columns["qw"]]).as_matrix()
    else:
        rotations = np.broadcast_to(model.tool_pose(PANDA_HOME)[1], (len(positions), 3, 3))
    return positions, rotations


def _read_csv(text: str) -> dict[str, np.ndarray]:
    header = text.split("\n", 1)[0].split(",")
    values = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    return {name: values[:, k] for k, name in enumerate(header)}


# Limits -------------------------------------------------------------------------------------------


def test_limit_table_agrees_with_the_robot_description(model):
    """The FCI joint position and velocity limits equal those of the Panda's URDF (a second source)."""
    np.testing.assert_allclose(PANDA_LIMITS.q_min, model.lower_limits, atol=1e-9)
    np.testing.assert_allclose(PANDA_LIMITS.q_max, model.upper_limits, atol=1e-9)
    np.testing.assert_allclose(PANDA_LIMITS.dq_max, model.pin_model.velocityLimit, atol=1e-9)
    assert PANDA_LIMITS.translation == (1.7, 13.0, 6500.0) and PANDA_LIMITS.rotation[0] == 2.5


def test_limit_ratios_of_a_sine_match_the_closed_form():
    """q = A sin(w t) on joint 2 and x = B sin(w t): ratios A w^k / limit_k and B w^k / limit_k."""
    t = np.arange(0.0, 2.0, 1e-4)
    w, a, b = 2 * np.pi * 1.5, 0.2, 0.05
    q = np.tile(0.5 * (PANDA_LIMITS.q_min + PANDA_LIMITS.q_max), (len(t), 1))
    q[:, 1] += a * np.sin(w * t)
    position = np.zeros((len(t), 3))
    position[:, 0] = b * np.sin(w * t)
    ratios = limit_ratios(t, position, q).values
    assert list(ratios) == list(LIMIT_KEYS)
    half = 0.5 * (PANDA_LIMITS.q_max[1] - PANDA_LIMITS.q_min[1])
    assert ratios["position"] == pytest.approx(a / half, rel=1e-6)
    for order, key in enumerate(("velocity", "acceleration", "jerk"), start=1):
        assert ratios[key] == pytest.approx(a * w**order / PANDA_LIMITS.joint(order)[1], rel=1e-3)
        cartesian = ratios[f"cartesian_{key}"]
        assert cartesian == pytest.approx(b * w**order / PANDA_LIMITS.translation[order - 1], rel=1e-3)


def test_rotational_ratio_of_a_constant_spin():
    """A tool spinning at 2 rad/s about z has a Cartesian velocity ratio of 2 / 2.5."""
    t = np.linspace(0.0, 1.0, 1001)
    rotations = Rotation.from_rotvec(np.c_[0 * t, 0 * t, 2.0 * t]).as_matrix()
    ratios = limit_ratios(t, np.zeros((len(t), 3)), None, rotations).values
    assert ratios["cartesian_velocity"] == pytest.approx(2.0 / 2.5, rel=1e-9)
    assert np.isnan(ratios["velocity"])


# Inverse kinematics -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SAMPLES)
def test_ik_has_no_self_motion_and_minimum_joint_travel(model, results, name):
    """Self-motion < 0.5 rad, and no joint travels > 10 % beyond a plain damped least-squares IK."""
    positions, rotations = _tool_poses(model, results[name])
    path = follow_path(model, positions, rotations)
    assert path.complete
    assert self_motion(model, path.q) < 0.5
    baseline = damped_least_squares_path(model, positions, rotations, path.q[0])
    travel = np.sum(np.abs(np.diff(path.q, axis=0)), axis=0)
    reference = np.sum(np.abs(np.diff(baseline, axis=0)), axis=0)
    assert np.all(travel <= 1.1 * reference + 1e-3)
    for k in range(0, len(positions), 97):  # pose error against forward kinematics
        p, R = model.tool_pose(path.q[k])
        assert np.linalg.norm(p - positions[k]) < 1e-5
        assert np.linalg.norm(Rotation.from_matrix(R @ rotations[k].T).as_rotvec()) < 1e-5


def test_self_motion_metric_counts_null_space_motion_only(model):
    """Moving along the null space at a fixed tool pose counts fully; a Cartesian move counts ~0."""
    q, steps = PANDA_HOME.copy(), [PANDA_HOME.copy()]
    for _ in range(100):
        J = model.tool_jacobian(q)
        null = np.linalg.svd(J)[2][-1]
        q = q + 1e-3 * null
        steps.append(q)
    assert self_motion(model, np.array(steps)) == pytest.approx(0.1, rel=1e-3)
    p, R = model.tool_pose(PANDA_HOME)
    line = p + np.linspace(0, 0.1, 200)[:, None] * np.array([1.0, 0.0, 0.0])
    path = follow_path(model, line, np.broadcast_to(R, (200, 3, 3)), PANDA_HOME)
    assert self_motion(model, path.q) < 1e-4


def test_start_configuration_is_the_one_nearest_the_ready_pose(model):
    """The start policy's configuration reaches the pose, and nearby solutions are farther from home."""
    target = PANDA_HOME + np.array([0.3, 0.2, -0.2, 0.3, 0.1, -0.2, 0.4])
    p, R = model.tool_pose(target)
    q, error = start_configuration(model, p, R)
    assert error < 1e-9
    distance = np.linalg.norm(q - PANDA_HOME)
    assert distance <= np.linalg.norm(target - PANDA_HOME) + 1e-9
    J = model.tool_jacobian(q)
    null = np.linalg.svd(J)[2][-1]
    for step in (-0.05, 0.05):  # moving along the self-motion manifold goes away from home
        moved = follow_path(model, p[None], R[None], q + step * null)
        assert np.linalg.norm(moved.q[0] - PANDA_HOME) >= distance - 1e-6


# Time laws ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SAMPLES)
@pytest.mark.parametrize("law", RETIMED)
def test_every_time_law_is_within_the_limits_at_1_khz(model, results, name, law):
    """Finite differences of the exported CSV at 1 kHz stay within every limit of the Panda."""
    trajectory = robot_trajectory(results[name], ExportConfig(time_law=law, rate_hz=1000.0), model)
    columns = _read_csv(trajectory_csv(trajectory.columns))
    t = columns["t"]
    assert t[0] == 0.0 and np.allclose(np.diff(t), 1e-3, atol=1e-9)
    q = np.column_stack([columns[f"q{k}"] for k in range(1, 8)])
    p = np.column_stack([columns[k] for k in "xyz"])
    dt = 1e-3
    for order, limit in enumerate((PANDA_LIMITS.dq_max, PANDA_LIMITS.ddq_max, PANDA_LIMITS.dddq_max), start=1):
        assert np.all(np.abs(np.diff(q, n=order, axis=0)) / dt**order <= limit + 1e-6)
        peak = np.max(np.linalg.norm(np.diff(p, n=order, axis=0), axis=1)) / dt**order
        assert peak <= PANDA_LIMITS.translation[order - 1]
    assert np.all(q >= PANDA_LIMITS.q_min) and np.all(q <= PANDA_LIMITS.q_max)
    if "qw" in columns:
        rotations = Rotation.from_quat(np.c_[columns["qx"], columns["qy"], columns["qz"], columns["qw"]])
        omega = (rotations[1:] * rotations[:-1].inv()).as_rotvec() / dt
        assert np.max(np.linalg.norm(omega, axis=1)) <= PANDA_LIMITS.rotation[0]
    report = trajectory.report()
    assert report["time_law"] == law
    assert report["duration_s"] == pytest.approx(t[-1], abs=1e-3)
    assert all(0 <= v <= 1 for v in report["limit_ratios"].values())
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    assert speed[0] < 0.01 and speed[-1] < 0.01  # every re-timed law starts and stops at rest


def test_time_optimal_uses_a_limit_and_is_the_fastest(model, results):
    """Time-optimal: some velocity or acceleration limit is reached (>= 90 %), and no other law is faster."""
    result = results["obstacle_course_synthetic"]
    durations = {}
    for law in RETIMED:
        trajectory = robot_trajectory(result, ExportConfig(time_law=law), model)
        durations[law] = trajectory.duration
        if law == "time-optimal":
            ratios = trajectory.ratios.values
            assert max(ratios["velocity"], ratios["acceleration"]) >= 0.9
    assert durations["time-optimal"] == min(durations.values())
    # The fastest uniform re-timing of the demonstration (its own timing compressed until a limit is
    # reached: velocity ratios scale by c, acceleration by c^2, jerk by c^3) is feasible, so the
    # optimum is below it; dropping the pauses and slowing only where the path asks for it, well below.
    plain = robot_trajectory(result, ExportConfig(), model).ratios.values
    orders = (("velocity", "acceleration", "jerk"), ("cartesian_velocity", "cartesian_acceleration", "cartesian_jerk"))
    c = max(max(plain[v], np.sqrt(plain[a]), np.cbrt(plain[j])) for v, a, j in orders)
    assert durations["time-optimal"] < 0.8 * c * result.demonstration.duration


def test_scaled_law_keeps_a_timing_within_limits_and_stretches_one_outside(model, results):
    """Scaled: no stretch when the demonstration is within the limits; else the smallest one (max ratio ~1)."""
    for name in SAMPLES:
        result = results[name]
        plain = robot_trajectory(result, ExportConfig(), model)
        scaled = robot_trajectory(result, ExportConfig(time_law="scaled"), model)
        worst = max(v for k, v in plain.ratios.values.items() if k != "position")
        if worst <= 1:
            # Eased into and out of rest where the path moves at its ends: each ramp of w = 1.5 v / a_ramp
            # (a smoothstep of the speed) covers half its length of the timing; one sample period of rounding.
            demo = result.demonstration
            ends = np.linalg.norm(result.position.spline.evaluate(np.array([0.0, 1.0]), 1), axis=1) / demo.duration
            ramps = [1.5 * v / 0.5 if v > 1e-3 else 0.0 for v in ends]
            period = demo.duration / (demo.n_samples - 1)
            assert scaled.duration == pytest.approx(demo.duration + 0.5 * sum(ramps), abs=period)
        else:
            assert scaled.duration > result.demonstration.duration
            assert 0.98 <= max(v for k, v in scaled.ratios.values.items() if k != "position") <= 1.0


def test_constant_speed_holds_the_requested_speed(model, results):
    """Constant speed: the tool moves at the requested speed (within 2 %) most of the time."""
    for speed in (0.05, 0.1):
        trajectory = robot_trajectory(
            results["obstacle_course_synthetic"], ExportConfig(time_law="constant-speed", speed=speed), model
        )
        c = trajectory.columns
        tool_speed = np.linalg.norm(np.c_[c["vx"], c["vy"], c["vz"]], axis=1)
        assert np.max(tool_speed) <= speed * 1.02
        assert np.mean(np.abs(tool_speed - speed) < 0.02 * speed) > 0.7


def test_demonstration_law_reproduces_the_optimized_samples(model, results):
    """The default export equals the optimization's own sampling of its splines, plus joints."""
    result = results["tilted_welding_synthetic"]
    trajectory = robot_trajectory(result, ExportConfig(), model)
    expected = result.sample()
    for key, values in expected.items():
        np.testing.assert_allclose(trajectory.columns[key], values, atol=1e-12, err_msg=key)
    assert trajectory.has_joints and trajectory.report()["time_law"] == "demonstration"


def test_derivative_columns_match_finite_differences(model, results):
    """The chain rule's velocities (tool and joints) agree with central differences of the positions."""
    trajectory = robot_trajectory(
        results["tilted_welding_synthetic"], ExportConfig(time_law="time-optimal", rate_hz=2000.0), model
    )
    c, dt = trajectory.columns, 1 / 2000.0
    p = np.c_[c["x"], c["y"], c["z"]]
    v = np.c_[c["vx"], c["vy"], c["vz"]]
    np.testing.assert_allclose((p[2:] - p[:-2]) / (2 * dt), v[1:-1], atol=2e-3)
    q = np.column_stack([c[f"q{k}"] for k in range(1, 8)])
    np.testing.assert_allclose((q[2:] - q[:-2]) / (2 * dt), trajectory.joint_velocities[1:-1], atol=5e-3)
    a = np.c_[c["ax"], c["ay"], c["az"]]
    np.testing.assert_allclose((v[2:] - v[:-2]) / (2 * dt), a[1:-1], atol=0.05)


def test_bad_time_law_options_are_refused_clearly():
    """Unknown law names, speeds and rates are refused with the valid values in the message."""
    with pytest.raises(InvalidParameterError, match="constant-speed"):
        ExportConfig(time_law="fastest")
    with pytest.raises(InvalidParameterError, match="speed"):
        ExportConfig(time_law="constant-speed", speed=5.0)
    with pytest.raises(InvalidParameterError, match="rate"):
        ExportConfig(rate_hz=0.0)


# Placement and reach ------------------------------------------------------------------------------


def test_placement_moves_and_turns_the_whole_trajectory(model, results):
    """Placed columns are R_z p + t, rotated velocities and orientations; the joints reach the placed poses."""
    result = results["tilted_welding_synthetic"]
    placement = Placement.parse("0.05,-0.1,0.02,20")
    base = robot_trajectory(result, ExportConfig(), model).columns
    placed = robot_trajectory(result, ExportConfig(placement=placement), model).columns
    Rz = Rotation.from_euler("z", 20, degrees=True)
    p = Rz.apply(np.c_[base["x"], base["y"], base["z"]]) + [0.05, -0.1, 0.02]
    np.testing.assert_allclose(np.c_[placed["x"], placed["y"], placed["z"]], p, atol=1e-12)
    np.testing.assert_allclose(
        np.c_[placed["vx"], placed["vy"], placed["vz"]], Rz.apply(np.c_[base["vx"], base["vy"], base["vz"]]), atol=1e-12
    )
    orientation = Rz * Rotation.from_quat(np.c_[base["qx"], base["qy"], base["qz"], base["qw"]])
    placed_orientation = Rotation.from_quat(np.c_[placed["qx"], placed["qy"], placed["qz"], placed["qw"]])
    assert np.max((orientation.inv() * placed_orientation).magnitude()) < 1e-9
    for k in range(0, len(placed["t"]), 211):
        q = np.array([placed[f"q{j}"][k] for j in range(1, 8)])
        position, R = model.tool_pose(q)
        np.testing.assert_allclose(position, p[k], atol=1e-5)
        assert (Rotation.from_matrix(R).inv() * placed_orientation[k]).magnitude() < 1e-5


def _reachable_by_bounded_least_squares(model, position, rotation, starts=12) -> bool:
    """A second solver: scipy's bounded least squares from random starts inside the joint limits."""
    from scipy.optimize import least_squares

    def residual(q):
        p, R = model.tool_pose(q)
        return np.r_[p - position, Rotation.from_matrix(rotation @ R.T).as_rotvec()]

    rng = np.random.default_rng(0)
    guesses = [PANDA_HOME] + [rng.uniform(PANDA_LIMITS.q_min, PANDA_LIMITS.q_max) for _ in range(starts)]
    for guess in guesses:
        fit = least_squares(residual, guess, bounds=(PANDA_LIMITS.q_min, PANDA_LIMITS.q_max), xtol=1e-12, ftol=1e-12)
        if np.max(np.abs(fit.fun)) < 1e-4:
            return True
    return False


def test_out_of_reach_exports_cartesian_only_and_names_the_first_sample(model, results):
    """A path moved partly out of reach: no q columns; a second solver cannot reach the named sample."""
    result = results["obstacle_course_synthetic"]
    trajectory = robot_trajectory(result, ExportConfig(placement=Placement((0.2, 0.0, 0.0))), model)
    assert not trajectory.has_joints and "x" in trajectory.columns
    bad = trajectory.first_unreachable
    assert bad is not None and bad.index > 0
    c = trajectory.columns
    down = model.tool_pose(PANDA_HOME)[1]
    position = np.array([c["x"][bad.index], c["y"][bad.index], c["z"][bad.index]])
    np.testing.assert_allclose(position, bad.position)
    assert not _reachable_by_bounded_least_squares(model, position, down)
    first = np.array([c["x"][0], c["y"][0], c["z"][0]])
    assert _reachable_by_bounded_least_squares(model, first, down)
    report = trajectory.report()
    assert report["first_unreachable"]["index"] == bad.index
    assert report["limit_ratios"]["velocity"] is None and report["limit_ratios"]["cartesian_velocity"] >= 0
    far = robot_trajectory(result, ExportConfig(placement=Placement((2.0, 0.0, 0.0))), model)
    assert far.first_unreachable.index == 0 and not far.has_joints


def test_placement_parsing_refuses_bad_text():
    """--place takes 3 or 4 numbers; anything else says what is valid."""
    assert Placement.parse("1,2,3").yaw_deg == 0.0
    assert Placement.from_value({"translation": [0.1, 0, 0], "yaw_deg": 90}).rotation[0, 1] == pytest.approx(-1.0)
    for text in ("1,2", "a,b,c", "1,2,3,4,5"):
        with pytest.raises(InvalidParameterError, match="X,Y,Z"):
            Placement.parse(text)


def test_stretching_a_time_law_scales_its_derivatives():
    """u_c(t) = u(t / c): du/dt scales by 1/c and d2u/dt2 by 1/c^2; the stretch factor takes the k-th root."""
    from app.robot.timing import TimeLawName, _table_law, stretch_factor

    t = np.linspace(0.0, 2.0, 2001)
    law = _table_law(TimeLawName.TIME_OPTIMAL, t, 0.5 - 0.5 * np.cos(np.pi * t / 2.0))
    c = 1.7
    slow = law.stretched(c)
    assert slow.duration == pytest.approx(2.0 * c) and slow.stretch == pytest.approx(c)
    probe = np.linspace(0.1, 1.9, 7)
    u, du, ddu = law.evaluate(probe)
    us, dus, ddus = slow.evaluate(c * probe)
    np.testing.assert_allclose(us, u, atol=1e-12)
    np.testing.assert_allclose(dus, du / c, rtol=1e-9)
    np.testing.assert_allclose(ddus, ddu / c**2, rtol=1e-6, atol=1e-9)
    assert stretch_factor({"position": 5.0, "velocity": 1.5, "acceleration": 4.0, "cartesian_jerk": 27.0}) == 3.0
    assert stretch_factor({"velocity": 0.5, "jerk": None}) == 1.0
