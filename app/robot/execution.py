"""Execution of a trajectory on the simulated Panda (paper 000 Sec. V-A, Table I).

The tool trajectory becomes a joint trajectory by inverse kinematics; its samples are
interpolated by a cubic spline in time to give the 1 kHz references q*, q*_dot, q*_ddot; a joint
space controller (inverse-dynamics feedforward plus PD, torques clipped to the Panda's limits)
tracks them in MuJoCo: computed torque, tau = M(q) (q*_ddot + K_p e + K_d e_dot) + C(q, q_dot) q_dot + g(q)
with e = q* - q, so that every joint's error obeys the same second-order law whatever its inertia
(a plain PD with the real robot's gains is unstable at 1 kHz on the light wrist of a model without
motor inertia). Tracking errors and torques are logged; their peak absolute values (PAV)
are the figures of Table I.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.interpolate
from scipy.spatial.transform import Rotation

from app.errors import InvalidParameterError
from app.robot.kinematics import trajectory_ik
from app.robot.model import PandaModel

__all__ = ["ExecutionLog", "JointController", "execute_joint_trajectory", "execute_tool_trajectory"]


@dataclass(frozen=True)
class JointController:
    """Gains of the computed-torque controller, per joint, in acceleration units.

    Attributes:
        bandwidth: omega [rad/s] of each joint's error dynamics e'' + 2 zeta omega e' + omega^2 e = 0.
        damping_ratio: zeta.
    """

    bandwidth: float = 30.0
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.bandwidth) and self.bandwidth > 0 and self.damping_ratio > 0):
            raise InvalidParameterError("the joint controller needs bandwidth > 0 and damping_ratio > 0")


@dataclass(frozen=True)
class ExecutionLog:
    """One execution, at the physics rate.

    Attributes:
        t: Shape (k,) [s].
        q_ref: Shape (k, 7), reference joint positions q* [rad].
        q: Shape (k, 7), measured joint positions [rad].
        tau: Shape (k, 7), commanded torques [N m].
    """

    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    tau: np.ndarray

    @property
    def tracking_error(self) -> np.ndarray:
        """q* - q, shape (k, 7) [rad]."""
        return self.q_ref - self.q

    def pav(self) -> dict:
        """Peak absolute values of tracking error and torque per joint (Table I)."""
        return {
            "pav_tracking_error": np.max(np.abs(self.tracking_error), axis=0).tolist(),
            "pav_torque": np.max(np.abs(self.tau), axis=0).tolist(),
            "duration_s": float(self.t[-1] - self.t[0]),
        }


def execute_joint_trajectory(
    model: PandaModel, t: np.ndarray, q_samples: np.ndarray, controller: JointController | None = None
) -> ExecutionLog:
    """Track a sampled joint trajectory in MuJoCo at the physics rate.

    Args:
        t: Shape (n,), sample times [s], increasing.
        q_samples: Shape (n, 7), joint positions [rad].
    """
    import mujoco

    controller = controller or JointController()
    if len(t) < 4:
        raise InvalidParameterError(f"a trajectory needs at least 4 samples to execute, got {len(t)}")
    spline = scipy.interpolate.CubicSpline(t, q_samples, axis=0, bc_type="clamped")
    dt = model.timestep
    times = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    q_ref, v_ref, a_ref = spline(times), spline(times, 1), spline(times, 2)
    data = mujoco.MjData(model.mj_model)
    data.qpos[:], data.qvel[:] = q_ref[0], v_ref[0]
    mujoco.mj_forward(model.mj_model, data)
    kp = controller.bandwidth**2
    kd = 2.0 * controller.damping_ratio * controller.bandwidth
    limits = model.effort_limits
    q_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref)
    for k in range(len(times)):
        q, v = data.qpos.copy(), data.qvel.copy()
        command = a_ref[k] + kp * (q_ref[k] - q) + kd * (v_ref[k] - v)
        tau = model.inverse_dynamics(q, v, command)  # M(q) command + C(q, v) v + g(q)
        tau = np.clip(tau, -limits, limits)
        q_log[k], tau_log[k] = q, tau
        data.ctrl[:] = tau
        mujoco.mj_step(model.mj_model, data)
    return ExecutionLog(times, q_ref, q_log, tau_log)


def execute_tool_trajectory(
    model: PandaModel,
    t: np.ndarray,
    positions: np.ndarray,
    quaternions: np.ndarray | None = None,
    controller: JointController | None = None,
) -> tuple[ExecutionLog, np.ndarray]:
    """IK, then execution; returns the log and the sampled joint trajectory (n, 7)."""
    rotations = None
    if quaternions is not None:
        rotations = Rotation.from_quat(np.asarray(quaternions)[:, [1, 2, 3, 0]]).as_matrix()
    q_samples = trajectory_ik(model, positions, rotations)
    return execute_joint_trajectory(model, t, q_samples, controller), q_samples
