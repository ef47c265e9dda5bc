"""The simulated Panda: model agreement, teaching controller, inverse kinematics, execution."""

import numpy as np
import pytest
from support import RECORDINGS

from app.io import read_demonstration
from app.robot import (
    PANDA_HOME,
    IkError,
    PandaModel,
    SimulatedHuman,
    TeachingConfig,
    TeachingSimulation,
    execute_joint_trajectory,
    execute_tool_trajectory,
    orientation_error,
    scripted_teaching,
    trajectory_ik,
)
from app.splines import optimize_demonstration


@pytest.fixture(scope="module")
def model():
    return PandaModel()


def test_mujoco_and_pinocchio_agree_on_pose_and_jacobian(model):
    """Tool pose and Jacobian from MuJoCo and Pinocchio agree to 1e-9 over random configurations."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(model.lower_limits, model.upper_limits)
        p, R = model.tool_pose(q)
        J = model.tool_jacobian(q)
        p2, R2, J2 = model.mujoco_tool_pose(q)
        np.testing.assert_allclose(p, p2, atol=1e-9)
        np.testing.assert_allclose(R, R2, atol=1e-9)
        np.testing.assert_allclose(J, J2, atol=1e-9)


def test_mujoco_and_pinocchio_agree_on_dynamics(model):
    """Mass matrix and bias forces agree, so Pinocchio's compensation fits MuJoCo's arm."""
    import mujoco

    rng = np.random.default_rng(1)
    data = mujoco.MjData(model.mj_model)
    for _ in range(20):
        q, v = rng.uniform(model.lower_limits, model.upper_limits), rng.normal(size=7)
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_forward(model.mj_model, data)
        M = np.zeros((7, 7))
        mujoco.mj_fullM(model.mj_model, data, M)
        np.testing.assert_allclose(M, model.mass_matrix(q), atol=1e-9)
        np.testing.assert_allclose(data.qfrc_bias, model.nonlinear_effects(q, v), atol=1e-9)


def test_jacobian_matches_finite_differences(model):
    """The linear Jacobian is the derivative of the tool position."""
    q = PANDA_HOME + 0.1
    J = model.tool_jacobian(q)
    h = 1e-7
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = h
        fd = (model.tool_pose(q + dq)[0] - model.tool_pose(q - dq)[0]) / (2 * h)
        np.testing.assert_allclose(J[:3, k], fd, atol=1e-7)


def test_gravity_compensation_holds_the_arm_still(model):
    """With no hand force the arm drifts <= 1 mm over 5 s."""
    sim = TeachingSimulation(model, TeachingConfig(hand_stiffness=0.0, hand_damping=0.0), PANDA_HOME + 0.3)
    start, _ = sim.tool_pose()
    for _ in range(5000):
        sim.step()
    assert np.linalg.norm(sim.tool_pose()[0] - start) <= 1e-3


def test_robot_follows_the_virtual_hand_with_locked_orientation(model):
    """At 0.1 m/s the tool trails the hand by a few mm, and a locked orientation stays within 1 degree."""
    sim = TeachingSimulation(model)
    start, locked = sim.tool_pose()
    velocity = np.array([0.6, 0.6, -0.5])
    velocity *= 0.1 / np.linalg.norm(velocity)
    lag, tilt = [], []
    for k in range(3000):
        t = k * 0.001
        sim.hand.position = start + velocity * min(t, 2.5)
        sim.hand.velocity = velocity if t < 2.5 else np.zeros(3)
        sim.step()
        p, R = sim.tool_pose()
        if k > 300:
            lag.append(np.linalg.norm(sim.hand.position - p))
        tilt.append(np.linalg.norm(orientation_error(locked, R)))
    assert max(lag) < 5e-3
    assert np.rad2deg(max(tilt)) < 1.0
    assert np.linalg.norm(sim.tool_pose()[0] - sim.hand.position) < 1e-3  # at rest it catches up


def test_torque_limits_are_respected(model):
    """A hand far away asks for more than the motors have: torques stay within the Panda's limits."""
    sim = TeachingSimulation(model)
    sim.hand.position = sim.tool_pose()[0] + np.array([0.5, 0.5, 0.5])
    peak = np.zeros(7)
    for _ in range(300):
        sim.step()
        peak = np.maximum(peak, np.abs(sim.last_torque))
    assert np.all(peak <= model.effort_limits + 1e-9)
    assert np.any(peak >= model.effort_limits - 1e-9)  # the limit was really reached


def test_ik_reaches_poses_within_limits(model):
    """IK reaches reachable poses (from random configurations) to 0.1 mm inside the joint limits."""
    rng = np.random.default_rng(2)
    positions, rotations = [], []
    for _ in range(20):
        q = np.clip(PANDA_HOME + rng.normal(scale=0.3, size=7), model.lower_limits + 0.01, model.upper_limits - 0.01)
        p, R = model.tool_pose(q)
        positions.append(p)
        rotations.append(R)
    for p, R in zip(positions, rotations, strict=True):
        q = trajectory_ik(model, p[None], R[None])[0]
        reached, R2 = model.tool_pose(q)
        assert np.linalg.norm(reached - p) < 1e-4
        assert np.linalg.norm(orientation_error(R, R2)) < 1e-4
        assert np.all(q >= model.lower_limits) and np.all(q <= model.upper_limits)


def test_ik_of_a_trajectory_is_continuous_and_refuses_unreachable_points(model):
    """Consecutive IK solutions stay close (no flips); a point 2 m away is refused clearly."""
    t = np.linspace(0, 1, 200)
    path = np.c_[0.45 + 0.1 * np.sin(2 * np.pi * t), 0.2 * np.cos(2 * np.pi * t), 0.3 + 0 * t]
    q = trajectory_ik(model, path)
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.1
    with pytest.raises(IkError, match="out of reach"):
        trajectory_ik(model, np.array([[2.0, 0.0, 0.5]]))


def test_joint_tracking_of_a_smooth_trajectory(model):
    """A rest-to-rest joint motion is tracked closely with torques inside the limits."""
    t = np.linspace(0, 4, 401)
    blend = 0.5 - 0.5 * np.cos(np.pi * t / 4)
    q = PANDA_HOME + 0.3 * blend[:, None]
    log = execute_joint_trajectory(model, t, q)
    assert np.max(np.abs(log.tracking_error)) < 1e-3
    assert np.all(np.abs(log.tau) <= model.effort_limits + 1e-9)


@pytest.mark.parametrize("name", ["obstacle_course_synthetic", "tilted_welding_synthetic"])
def test_optimized_trajectory_lowers_tracking_error_and_torque(model, name):
    """On the sample demonstrations, every joint's peak tracking error and torque drop (Table I)."""
    demo = read_demonstration(RECORDINGS / f"{name}.csv")
    columns = optimize_demonstration(demo).sample()
    raw, _ = execute_tool_trajectory(model, demo.t, demo.position, demo.quaternion)
    quat = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
    optimized, _ = execute_tool_trajectory(model, demo.t, np.c_[columns["x"], columns["y"], columns["z"]], quat)
    before, after = raw.pav(), optimized.pav()
    assert np.all(np.array(after["pav_tracking_error"]) < np.array(before["pav_tracking_error"]))
    assert np.all(np.array(after["pav_torque"]) < np.array(before["pav_torque"]))


def test_scripted_teaching_is_reproducible_and_recorded_at_its_rate(model):
    """The same seed gives the same demonstration, another seed another; sampled at 100 Hz, near the intended path."""
    short = [scripted_teaching("obstacle-course", duration=5.0, seed=seed, model=model) for seed in (3, 3, 4)]
    np.testing.assert_array_equal(short[0].demonstration.position, short[1].demonstration.position)
    assert not np.array_equal(short[0].demonstration.position, short[2].demonstration.position)
    # The course takes about 56 s at the hand's own pace; in 40 s the hand is brisk (peak 0.38 m/s).
    a = scripted_teaching("obstacle-course", duration=40.0, seed=3, model=model)
    np.testing.assert_allclose(np.diff(a.demonstration.t), 0.01, atol=1e-9)
    assert np.array_equal(a.demonstration.t, np.arange(a.demonstration.n_samples) / 100.0)
    assert np.max(np.linalg.norm(a.demonstration.position - a.hand_path, axis=1)) < 0.015


@pytest.mark.parametrize("rate_hz", [100.0, 30.0])
def test_a_long_scripted_take_is_stamped_exactly_k_over_rate(rate_hz):
    """A minute of 1 kHz physics steps: sample k is stamped exactly k / rate (summing 1 / rate differs from the
    sixth sample on, at both rates) and taken at the first step at or after k / rate, as the studio's take
    recorder does."""
    from app.robot import Recorder

    summed = np.cumsum(np.full(10, 1.0 / rate_hz))
    assert np.any(summed != np.arange(1, 11) / rate_hz)  # what exact equality catches within the first samples
    timestep, steps = 0.001, 60_000
    recorder = Recorder(rate_hz)
    taken = []
    pose, rotation = np.zeros(3), np.eye(3)
    for k in range(steps + 1):
        t = k * timestep
        if recorder.due(t):
            recorder.add(pose, rotation, 0.5)
            taken.append(t)
    n = len(recorder.t)
    expected = np.arange(n) / rate_hz
    assert n == int(steps * timestep * rate_hz + 1e-6) + 1
    assert np.array_equal(np.array(recorder.t), expected)
    # the step that took sample k is the first at or after k / rate (within the 1e-9 s of rounding due allows)
    assert np.all(np.array(taken) >= expected - 1e-9) and np.all(np.array(taken) - timestep < expected - 1e-9)


def test_simulated_human_tremor_band_and_calmer_when_stiff():
    """The tremor's spectral peak lies in 8-12 Hz; a stiff hand moves less."""
    t = np.arange(0, 20, 0.001)

    def offsets(stiffness):
        human = SimulatedHuman(seed=5, jerks_per_minute=0.0)
        return np.array([human.offset(ti, stiffness) for ti in t])

    relaxed, stiff = offsets(0.0), offsets(1.0)
    spectrum = np.abs(np.fft.rfft(relaxed[:, 0]))
    freqs = np.fft.rfftfreq(len(t), 0.001)
    assert 8.0 <= freqs[np.argmax(spectrum)] <= 12.0
    amplitude = np.max(np.abs(relaxed), axis=0)
    assert np.all(amplitude <= 3e-3 * 1.2) and np.all(amplitude >= 1e-3 / np.sqrt(3))
    assert np.std(stiff) < 0.6 * np.std(relaxed)
