"""Run a joint trajectory on a Franka through libfranka (franky): a real Panda or franka-sim.

The robot first moves slowly to the trajectory's start (a franky ``JointMotion`` at 20 % of the
robot's dynamics), then follows the trajectory: its samples every WAYPOINT_STEP_S become franky
joint waypoints with their positions and velocities, each reached after that step (franky joins
them by ruckig, jerk-limited, and libfranka sends the commands at 1 kHz). Every control cycle is
logged: the measured joint positions and torques against the trajectory at the same time. The
figures are those of the built-in simulation (app.robot.execution): the peak absolute tracking
error and torque per joint, and the duration; with them the host, the libfranka version and
``errors``: every libfranka exception and reflex, empty when none.

franky needs ``RealtimeConfig.Ignore`` on a kernel without real-time scheduling (franka-sim, a
laptop); on a real Panda's real-time workstation it is harmless.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from importlib import metadata

import numpy as np

from app.errors import InvalidParameterError, TeachingError
from app.robot.limits import PANDA_LIMITS

__all__ = ["WAYPOINT_STEP_S", "RobotExecution", "RobotUnavailableError", "execute_on_robot", "libfranka_version"]

WAYPOINT_STEP_S = 0.01  # [s] between the waypoints franky joins (10 control cycles)
START_DYNAMICS = 0.2  # share of the robot's dynamics for the motion to the start (slow)
SETTLED_RAD = 1e-3  # [rad, rad/s] the arm rests at the start when within this of it, this slow
# libfranka 0.21 speaks the FR3's protocol, and an FR3 (or franka-sim) checks the FR3's joint limits:
# 10 rad/s^2 and 5,000 rad/s^3 on every joint (FCI "Limits for Franka Research 3"), below the Panda's
# on some joints. franky joins the waypoints within a share of the smaller of the two, so that it
# never commands what the robot would refuse.
FR3_JOINT_ACCELERATION = 10.0
FR3_JOINT_JERK = 5000.0
LIMIT_SHARE = 0.9  # franky plans within this share of them: the robot checks its commands' differences


class RobotUnavailableError(TeachingError):
    """franky is missing or no robot answers at the host."""


def libfranka_version() -> str:
    """The version of the libfranka bundled with franky (from the wheel's library file)."""
    try:
        files = metadata.files("franky-control") or []
    except metadata.PackageNotFoundError:
        return "unknown (franky-control is not installed)"
    for entry in files:
        found = re.search(r"libfranka[^/]*\.so\.(\d+\.\d+\.\d+)$", str(entry))
        if found:
            return found.group(1)
    return "unknown"


@dataclass
class RobotExecution:
    """What libfranka reported while a trajectory ran (per control cycle: t, q, tau_J, q_c)."""

    host: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    commanded: np.ndarray
    tracking_error: np.ndarray
    errors: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def pav(self) -> dict:
        """Peak absolute tracking error [rad] and torque [N m] per joint, as the built-in simulation's."""
        empty = len(self.t) == 0
        return {
            "pav_tracking_error": [0.0] * 7 if empty else np.abs(self.tracking_error).max(axis=0).tolist(),
            "pav_torque": [0.0] * 7 if empty else np.abs(self.tau).max(axis=0).tolist(),
            "duration_s": self.duration,
            "control_cycles": int(len(self.t)),
            "errors": list(self.errors),
        }


def _waypoints(franky, t: np.ndarray, q: np.ndarray, dq: np.ndarray, step_s: float) -> list:
    stride = max(1, int(round(step_s / float(np.median(np.diff(t))))))
    index = np.r_[np.arange(stride, len(t) - 1, stride), len(t) - 1]
    previous, points = 0, []
    for i in index:
        ms = max(1, int(round((t[i] - t[previous]) * 1000.0)))
        velocity = dq[i] if i < len(t) - 1 else np.zeros(7)
        state = franky.JointState(np.asarray(q[i], float), np.asarray(velocity, float))
        points.append(franky.JointWaypoint(state, minimum_time=franky.Duration(ms)))
        previous = i
    return points


def _settle(robot, target: np.ndarray, timeout: float = 3.0) -> None:
    """Wait until the arm rests at the start: franky begins the next motion from the measured state,
    and an arm still settling there would make its first command jump (a velocity discontinuity)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = robot.current_joint_state
        if np.max(np.abs(state.position - target)) < SETTLED_RAD and np.max(np.abs(state.velocity)) < SETTLED_RAD:
            return
        time.sleep(0.02)


def _connect(host: str):
    try:
        import franky
    except ImportError as error:  # the wheel exists for Linux x86_64 only
        raise RobotUnavailableError(f"franky (franky-control) is not installed: {error}") from None
    try:
        robot = franky.Robot(host, realtime_config=franky.RealtimeConfig.Ignore)
    except Exception as error:  # libfranka raises NetworkException, IncompatibleVersionException, ...
        raise RobotUnavailableError(f"no Franka answered at {host}: {error}") from None
    return franky, robot


def execute_on_robot(host: str, t: np.ndarray, q: np.ndarray, dq: np.ndarray) -> RobotExecution:
    """Move to q[0] slowly, then follow (t, q, dq) through libfranka; log every control cycle.

    Args:
        host: the robot's address (a Panda with FCI on, or ``python -m app robot-sim``'s).
        t: Shape (k,), sample times [s], increasing.
        q: Shape (k, 7), joint positions [rad].
        dq: Shape (k, 7), joint velocities [rad/s].

    Raises:
        RobotUnavailableError: franky is missing or nothing answers at host.
        InvalidParameterError: the arrays do not fit.
    """
    t, q, dq = (np.asarray(a, dtype=float) for a in (t, q, dq))
    if t.ndim != 1 or len(t) < 2 or q.shape != (len(t), 7) or dq.shape != q.shape or np.any(np.diff(t) <= 0):
        raise InvalidParameterError("a robot trajectory needs increasing times and 7 joint positions and velocities")
    franky, robot = _connect(host)
    errors: list[str] = []
    log: list[tuple] = []
    try:
        robot.recover_from_errors()
        robot.joint_acceleration_limit.set(LIMIT_SHARE * np.minimum(PANDA_LIMITS.ddq_max, FR3_JOINT_ACCELERATION))
        robot.joint_jerk_limit.set(LIMIT_SHARE * np.minimum(PANDA_LIMITS.dddq_max, FR3_JOINT_JERK))
        robot.relative_dynamics_factor = START_DYNAMICS
        robot.move(franky.JointMotion(franky.JointState(q[0])))
        _settle(robot, q[0])
        robot.relative_dynamics_factor = 1.0
        motion = franky.JointWaypointMotion(_waypoints(franky, t - t[0], q, dq, WAYPOINT_STEP_S))
        motion.register_callback(
            lambda state, _step, relative, _absolute, command: log.append(
                (relative.to_sec(), np.array(state.q), np.array(state.tau_J), np.array(command.q))
            )
        )
        robot.move(motion)
    except Exception as error:  # franky's ControlException, CommandException, ... carry libfranka's words
        errors.append(f"{type(error).__name__}: {error}")
    finally:
        if robot.has_errors:
            errors.append(f"robot errors: {robot.state.current_errors}")
            robot.recover_from_errors()
    if log:
        times = np.array([row[0] for row in log])
        measured = np.array([row[1] for row in log])
        torque = np.array([row[2] for row in log])
        commanded = np.array([row[3] for row in log])
    else:
        times, measured, torque, commanded = np.zeros(0), np.zeros((0, 7)), np.zeros((0, 7)), np.zeros((0, 7))
    reference = np.column_stack([np.interp(times, t - t[0], q[:, k]) for k in range(7)]) if log else measured
    return RobotExecution(host, times, measured, torque, commanded, reference - measured, errors)
