"""Execution as on the real robot: Franka's joint impedance gains on a model with motor armature."""

import numpy as np
import pytest

from app.robot import (
    FRANKA_DAMPING,
    FRANKA_STIFFNESS,
    PANDA_HOME,
    JointController,
    JointImpedanceController,
    PandaModel,
    execute_joint_trajectory,
)
from app.robot.model import JOINT_ARMATURE


@pytest.fixture(scope="module")
def model():
    return PandaModel()


def _rest_to_rest(seconds=2.0):
    t = np.linspace(0, seconds, 201)
    blend = 0.5 - 0.5 * np.cos(np.pi * t / seconds)
    return t, PANDA_HOME + 0.3 * blend[:, None]


def test_the_model_carries_the_motor_armature_in_both_engines(model):
    """MuJoCo and Pinocchio both add the armature (0.1 kg m^2) to the mass matrix's diagonal."""
    assert np.all(model.mj_model.dof_armature == JOINT_ARMATURE)
    bare = model.pin_model.copy()
    bare.armature[:] = 0.0
    import pinocchio as pin

    M_bare = pin.crba(bare, bare.createData(), PANDA_HOME)
    M_bare = np.triu(M_bare) + np.triu(M_bare, 1).T
    np.testing.assert_allclose(model.mass_matrix(PANDA_HOME) - M_bare, JOINT_ARMATURE * np.eye(7), atol=1e-12)


def test_franka_gains_track_closely_with_armature_and_not_without():
    """With the armature, Franka's gains track a rest-to-rest motion within 2 mrad; without it the wrist
    (joint 7, light, K_d = 15) loses more than 5x that accuracy at 1 kHz."""
    t, q = _rest_to_rest()
    with_armature = PandaModel()
    log = execute_joint_trajectory(with_armature, t, q)
    assert JointImpedanceController().stiffness == FRANKA_STIFFNESS
    assert JointImpedanceController().damping == FRANKA_DAMPING
    error = np.max(np.abs(log.tracking_error), axis=0)
    assert np.all(error < 2e-3)
    assert np.all(np.abs(log.tau) <= with_armature.effort_limits + 1e-9)
    bare = PandaModel()
    bare.mj_model.dof_armature[:] = 0.0
    bare.pin_model.armature[:] = 0.0
    bare.pin_data = bare.pin_model.createData()
    bare_error = np.max(np.abs(execute_joint_trajectory(bare, t, q).tracking_error), axis=0)
    assert bare_error[6] > 5 * error[6]


def test_impedance_error_follows_the_unmodelled_inertia(model):
    """Without inertial feedforward, the steady error of a constant joint acceleration a is about
    M_kk a / K_p (Hooke's law on the impedance): checked on joint 1 within 30 %."""
    seconds, a = 1.0, 0.5
    t = np.linspace(0, seconds, 1001)
    q = np.tile(PANDA_HOME, (len(t), 1))
    q[:, 0] += 0.5 * a * t**2
    log = execute_joint_trajectory(model, t, q)
    middle = slice(400, 900)  # after the start transient (time constant K_d / K_p ~ 0.1 s)
    # Coriolis, gravity and the joints' damping are compensated: what is left on joint 1 is M_11 a.
    M11 = model.mass_matrix(PANDA_HOME)[0, 0]
    expected = M11 * a / FRANKA_STIFFNESS[0]
    assert np.median(log.tracking_error[middle, 0]) == pytest.approx(expected, rel=0.3)


def test_interpolation_keeps_the_trajectory_end_velocity(model):
    """A joint moving at constant speed is interpolated exactly, ends included (no clamped end)."""
    t = np.linspace(0, 1, 101)
    q = np.tile(PANDA_HOME, (len(t), 1))
    q[:, 3] += 0.2 * t
    log = execute_joint_trajectory(model, t, q, JointController())
    np.testing.assert_allclose(log.q_ref[:, 3], PANDA_HOME[3] + 0.2 * log.t, atol=1e-12)
