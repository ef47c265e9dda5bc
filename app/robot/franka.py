"""Run a joint trajectory on a Franka through libfranka (franky): a real robot or franka-sim.

One franky motion moves the robot slowly to the trajectory's start (at 20 % of the robot's
dynamics), holds it there for HOLD_S, then follows the trajectory: its samples every WAYPOINT_STEP_S
become franky joint waypoints with their positions and velocities, each reached after that step
(franky joins them by ruckig, jerk-limited, and libfranka sends the commands at 1 kHz). Every
control cycle is logged: the measured joint positions and torques against the trajectory at the same time. The
figures are those of the built-in simulation (app.robot.execution): the peak absolute tracking
error and torque per joint, and the duration; with them the host, the libfranka version and
``errors``: every libfranka exception and reflex, empty when none.

franky needs ``RealtimeConfig.Ignore`` on a kernel without real-time scheduling (franka-sim, a
laptop); on a real Panda's real-time workstation it is harmless.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from importlib import metadata

import numpy as np

from app.errors import InvalidParameterError, TeachingError
from app.robot.limits import PANDA_LIMITS, PandaLimits

__all__ = [
    "WAYPOINT_STEP_S",
    "RobotExecution",
    "RobotUnavailableError",
    "execute_on_robot",
    "execute_samples_on_robot",
    "libfranka_version",
    "robot_joint_limits",
    "robot_limits",
]

WAYPOINT_STEP_S = 0.02  # [s] between the waypoints franky joins (20 control cycles; at 10 ruckig lost the path)
START_DYNAMICS = 0.2  # share of the robot's dynamics for the motion to the start (slow)
TORQUE_WINDOW = 41  # control cycles of the Savitzky-Golay derivatives of measured positions (41 ms)
HOLD_S = 0.5  # [s] the arm holds the start before the trajectory (it settles there)
# libfranka 0.21 speaks the FR3's protocol, and an FR3 (or franka-sim) checks the FR3's joint limits:
# 10 rad/s^2 and 5,000 rad/s^3 on every joint (FCI "Limits for Franka Research 3"), below the Panda's
# on some joints. franky joins the waypoints within a share of the smaller of the two, so that it
# never commands what the robot would refuse.
FR3_JOINT_ACCELERATION = 10.0
FR3_JOINT_JERK = 5000.0
LIMIT_SHARE = 0.9  # franky plans within this share of them: the robot checks its commands' differences
TRAJECTORY_SHARE = 0.6  # the trajectories sent keep within this share (franky joins them without cutting)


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
    from_robot: bool = True  # the torques are the robot's tau_J (else the model's)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def torque_reported(self) -> bool:
        """Whether the robot reported joint torques (franka-sim reports none under position control)."""
        return bool(len(self.t)) and bool(np.any(self.tau != 0.0))

    def with_model_torques(self, model) -> RobotExecution:
        """When the robot reported no torques: the Panda model's inverse dynamics of the measured motion,
        gravity included. Velocities and accelerations are the measured positions' Savitzky-Golay
        derivatives (cubic, over TORQUE_WINDOW control cycles): plain differences of positions measured
        to 1e-5 rad at 1 kHz would make accelerations of 10 rad/s^2 out of the noise alone."""
        if self.torque_reported or len(self.t) < TORQUE_WINDOW:
            return self
        from scipy.signal import savgol_filter

        step = float(np.median(np.diff(self.t)))
        dq = savgol_filter(self.q, TORQUE_WINDOW, 3, deriv=1, delta=step, axis=0)
        ddq = savgol_filter(self.q, TORQUE_WINDOW, 3, deriv=2, delta=step, axis=0)
        tau = np.array([model.inverse_dynamics(a, b, c) for a, b, c in zip(self.q, dq, ddq, strict=True)])
        return RobotExecution(self.host, self.t, self.q, tau, self.commanded, self.tracking_error, self.errors, False)

    def pav(self) -> dict:
        """Peak absolute tracking error [rad] and torque [N m] per joint, as the built-in simulation's."""
        empty = len(self.t) == 0
        return {
            "pav_tracking_error": [0.0] * 7 if empty else np.abs(self.tracking_error).max(axis=0).tolist(),
            "pav_torque": [0.0] * 7 if empty else np.abs(self.tau).max(axis=0).tolist(),
            "torque_source": "the robot (tau_J)" if self.from_robot else "the model's inverse dynamics of the motion",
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
        step = franky.Duration(ms)  # reached after its step, and never waited for longer (no lag builds up)
        points.append(franky.JointWaypoint(state, minimum_time=step, max_total_duration=step))
        previous = i
    return points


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


def robot_limits() -> PandaLimits:
    """The limits an export keeps to run through libfranka 0.21: the Panda's, with the joint acceleration
    and jerk within TRAJECTORY_SHARE of the FR3's (below what franky plans within, robot_joint_limits)."""
    return replace(
        PANDA_LIMITS,
        ddq_max=np.minimum(PANDA_LIMITS.ddq_max, TRAJECTORY_SHARE * FR3_JOINT_ACCELERATION),
        dddq_max=np.minimum(PANDA_LIMITS.dddq_max, TRAJECTORY_SHARE * FR3_JOINT_JERK),
    )


def robot_joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """The joint acceleration and jerk franky plans within: LIMIT_SHARE of the Panda's and the FR3's smaller."""
    return (
        LIMIT_SHARE * np.minimum(PANDA_LIMITS.ddq_max, FR3_JOINT_ACCELERATION),
        LIMIT_SHARE * np.minimum(PANDA_LIMITS.dddq_max, FR3_JOINT_JERK),
    )


def execute_on_robot(
    host: str,
    t: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    waypoint_step_s: float = WAYPOINT_STEP_S,
    joint_limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> RobotExecution:
    """Move to q[0] slowly, then follow (t, q, dq) through libfranka; log every control cycle.

    Args:
        host: the robot's address (a Panda with FCI on, or ``python -m app robot-sim``'s).
        t: Shape (k,), sample times [s], increasing.
        q: Shape (k, 7), joint positions [rad].
        dq: Shape (k, 7), joint velocities [rad/s].
        waypoint_step_s: the time between the waypoints franky joins [s].
        joint_limits: the joint acceleration and jerk franky plans within (default robot_joint_limits()).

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
    # One motion: the slow move to the start, a hold there, then the trajectory. Between two motions
    # the arm is not servoed (franka-sim lets it drift by centimetres), and the next motion starts from
    # where it drifted to.
    start = franky.JointWaypoint(
        franky.JointState(q[0]),
        relative_dynamics_factor=START_DYNAMICS,
        hold_target_duration=franky.Duration(int(HOLD_S * 1000)),
    )
    try:
        robot.recover_from_errors()
        acceleration, jerk = joint_limits or robot_joint_limits()
        robot.joint_acceleration_limit.set(acceleration)
        robot.joint_jerk_limit.set(jerk)
        robot.relative_dynamics_factor = 1.0
        motion = franky.JointWaypointMotion([start, *_waypoints(franky, t - t[0], q, dq, waypoint_step_s)])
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
    return _execution(host, log, t, q, errors)


def _execution(host: str, log: list[tuple], t: np.ndarray, q: np.ndarray, errors: list[str]) -> RobotExecution:
    """The trajectory's part of the log, on the trajectory's clock: from the end of the hold at the start
    (HOLD_S after the command first reaches q[0])."""
    empty = np.zeros((0, 7))
    if not log:
        return RobotExecution(host, np.zeros(0), empty, empty, empty, empty, errors)
    times = np.array([row[0] for row in log])
    commanded = np.array([row[3] for row in log])
    reached = np.flatnonzero(np.max(np.abs(commanded - q[0]), axis=1) < 1e-9)
    if len(reached) == 0:  # stopped before the start was reached
        return RobotExecution(host, np.zeros(0), empty, empty, empty, empty, errors)
    begin = times[reached[0]] + HOLD_S
    keep = times >= begin - 1e-9
    times = times[keep] - begin
    measured = np.array([row[1] for row in log])[keep]
    torque = np.array([row[2] for row in log])[keep]
    reference = np.column_stack([np.interp(times, t - t[0], q[:, k]) for k in range(7)])
    return RobotExecution(host, times, measured, torque, commanded[keep], reference - measured, errors)


def execute_samples_on_robot(host: str, model, t: np.ndarray, q: np.ndarray) -> RobotExecution:
    """Joint samples (t, q) through libfranka: resampled at 1 kHz by the built-in execution's spline
    (not-a-knot), torques from the model where the robot reports none."""
    import scipy.interpolate

    spline = scipy.interpolate.CubicSpline(t, q, axis=0, bc_type="not-a-knot")
    times = np.arange(t[0], t[-1] + 0.5e-3, 1e-3)
    times[-1] = min(times[-1], t[-1])
    return execute_on_robot(host, times, spline(times), spline(times, 1)).with_model_torques(model)
