"""Execution of a trajectory on the simulated Panda (paper 000 Sec. V-A, Table I).

The tool trajectory becomes a joint trajectory by minimum-norm inverse kinematics; its samples are
interpolated by a cubic spline in time with not-a-knot ends (the trajectory keeps its own end
velocity; a clamped end would force it to zero) to give the 1 kHz references q*, q*_dot, q*_ddot.
The default controller is the Panda's joint impedance controller with the gains of libfranka's
``joint_impedance_control`` example, tau = K_p (q* - q) + K_d (q*_dot - q_dot) + C(q, q_dot) q_dot,
on top of the gravity compensation (and, as the robot's firmware does for its friction, the
compensation of the joints' viscous damping); the model's joints carry their motors' armature,
which is what makes those gains stable at 1 kHz. The computed-torque controller
tau = M(q) (q*_ddot + K_p e + K_d e_dot) + C q_dot + g + D q_dot is kept as an option. Torques are
clipped to the Panda's limits. Tracking errors and torques are logged; their peak absolute values
(PAV) are the figures of Table I.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.interpolate
from scipy.spatial.transform import Rotation

from app.errors import InvalidParameterError
from app.robot.kinematics import trajectory_ik
from app.robot.model import JOINT_DAMPING, PandaModel
from app.splines.sampling import MAX_EXPORT_ROWS

__all__ = [
    "FRANKA_DAMPING",
    "FRANKA_STIFFNESS",
    "ExecutionLog",
    "JointController",
    "JointImpedanceController",
    "execute_joint_trajectory",
    "execute_tool_trajectory",
]

# libfranka examples/joint_impedance_control.cpp: k_gains [N m/rad] and d_gains [N m s/rad].
FRANKA_STIFFNESS = (600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0)
FRANKA_DAMPING = (50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0)


@dataclass(frozen=True)
class JointImpedanceController:
    """The Panda's joint impedance law with gravity compensation.

    Attributes:
        stiffness: K_p per joint [N m/rad].
        damping: K_d per joint [N m s/rad].
    """

    stiffness: tuple[float, ...] = FRANKA_STIFFNESS
    damping: tuple[float, ...] = FRANKA_DAMPING

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping"):
            values = np.asarray(getattr(self, name), dtype=float)
            if values.shape != (7,) or not np.all(np.isfinite(values)) or np.any(values < 0):
                raise InvalidParameterError(f"joint impedance {name} must be 7 numbers >= 0, got {getattr(self, name)}")
            object.__setattr__(self, name, tuple(float(v) for v in values))

    def torque(self, model: PandaModel, q, v, q_ref, v_ref, a_ref) -> np.ndarray:
        kp, kd = np.asarray(self.stiffness), np.asarray(self.damping)
        return kp * (q_ref - q) + kd * (v_ref - v) + model.nonlinear_effects(q, v) + JOINT_DAMPING * v


@dataclass(frozen=True)
class JointController:
    """The computed-torque controller (an option): gains per joint, in acceleration units.

    Attributes:
        bandwidth: omega [rad/s] of each joint's error dynamics e'' + 2 zeta omega e' + omega^2 e = 0.
        damping_ratio: zeta.
    """

    bandwidth: float = 30.0
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.bandwidth) and self.bandwidth > 0 and self.damping_ratio > 0):
            raise InvalidParameterError("the joint controller needs bandwidth > 0 and damping_ratio > 0")

    def torque(self, model: PandaModel, q, v, q_ref, v_ref, a_ref) -> np.ndarray:
        kp = self.bandwidth**2
        kd = 2.0 * self.damping_ratio * self.bandwidth
        command = a_ref + kp * (q_ref - q) + kd * (v_ref - v)
        return model.inverse_dynamics(q, v, command) + JOINT_DAMPING * v  # M command + C v + g + D v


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
    model: PandaModel,
    t: np.ndarray,
    q_samples: np.ndarray,
    controller: JointImpedanceController | JointController | None = None,
) -> ExecutionLog:
    """Track a sampled joint trajectory in MuJoCo at the physics rate.

    Args:
        t: Shape (n,), sample times [s], increasing.
        q_samples: Shape (n, 7), joint positions [rad].
        controller: default: the Panda's joint impedance controller with Franka's example gains.

    Raises:
        InvalidParameterError: fewer than 4 samples, or more than MAX_EXPORT_ROWS physics steps (refused
            before anything is allocated).
    """
    import mujoco

    controller = controller or JointImpedanceController()
    t = np.asarray(t, dtype=float)
    if len(t) < 4:
        raise InvalidParameterError(f"a trajectory needs at least 4 samples to execute, got {len(t)}")
    dt = model.timestep
    steps = (t[-1] - t[0]) / dt
    if not steps <= MAX_EXPORT_ROWS:  # the physics steps, counted before anything is allocated
        raise InvalidParameterError(
            f"the trajectory lasts {t[-1] - t[0]:.4g} s: {steps:.4g} physics steps of {dt * 1e3:g} ms, more than the "
            f"{MAX_EXPORT_ROWS} an execution may take ({MAX_EXPORT_ROWS * dt:g} s); execute a shorter trajectory"
        )
    spline = scipy.interpolate.CubicSpline(t, q_samples, axis=0, bc_type="not-a-knot")
    times = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    q_ref, v_ref, a_ref = spline(times), spline(times, 1), spline(times, 2)
    data = mujoco.MjData(model.mj_model)
    data.qpos[:], data.qvel[:] = q_ref[0], v_ref[0]
    mujoco.mj_forward(model.mj_model, data)
    limits = model.effort_limits
    q_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref)
    for k in range(len(times)):
        q, v = data.qpos.copy(), data.qvel.copy()
        tau = controller.torque(model, q, v, q_ref[k], v_ref[k], a_ref[k])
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
    controller: JointImpedanceController | JointController | None = None,
) -> tuple[ExecutionLog, np.ndarray]:
    """IK, then execution; returns the log and the sampled joint trajectory (n, 7)."""
    rotations = None
    if quaternions is not None:
        rotations = Rotation.from_quat(np.asarray(quaternions)[:, [1, 2, 3, 0]]).as_matrix()
    q_samples = trajectory_ik(model, positions, rotations)
    return execute_joint_trajectory(model, t, q_samples, controller), q_samples
