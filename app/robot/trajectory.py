"""The robot-ready trajectory: optimized path -> placement -> time law -> samples -> IK -> limits.

One function, :func:`robot_trajectory`, composes every export (CSV, MCAP, the report's
``time_law``, ``duration_s`` and ``limit_ratios``) from an optimization result:

1. the optimized Cartesian path s(u), u in [0, 1], and its orientation when taught (else the tool
   keeps the ready pose's orientation, pointing down);
2. placement in the robot's base frame (rotation about z, translation);
3. the joint path q(u): minimum-norm IK (app.robot.ik) on a grid of u (the demonstration's
   samples; at least 2,001 and at most 20,001 points), interpolated by a C2 cubic spline in u;
4. the time law u(t) (app.robot.timing), stretched when a limit would be exceeded;
5. samples at the export rate, with derivatives by the chain rule
   (v = s' u_dot, a = s'' u_dot^2 + s' u_ddot, the same for q);
6. limit ratios by finite differences at 1 kHz (or the export rate, if higher) of the timing.

When a pose of the path is out of the Panda's reach (after placement), the Cartesian trajectory
is still exported, without joints; ``first_unreachable`` names the first sample out of reach.

Every size is checked before the work that allocates it (:func:`_check_sizes`, before the IK):
the export's rows (duration x rate, MAX_EXPORT_ROWS) and a re-timed law's duration
(MAX_TIMED_SECONDS; for ``constant-speed`` estimated as path length / speed). The IK grid and the
limit check's grid are bounded by construction (_MAX_PATH_POINTS, _MAX_CHECK_ROWS).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import scipy.interpolate

from app.errors import InvalidParameterError
from app.robot.config import ExportConfig
from app.robot.ik import follow_path
from app.robot.limits import PANDA_LIMITS, LimitRatios, limit_ratios
from app.robot.model import PANDA_HOME, PandaModel
from app.robot.placement import Placement
from app.robot.timing import (
    MAX_TIMED_SECONDS,
    ROTATION_LENGTH,
    TimeLaw,
    TimeLawName,
    check_timed_duration,
    constant_speed_law,
    demonstration_law,
    stretch_factor,
    time_optimal_law,
)
from app.splines.sampling import MAX_EXPORT_ROWS, MAX_RATE_HZ

__all__ = [
    "RobotTrajectory",
    "Unreachable",
    "robot_trajectory",
    "shared_model",
]

CHECK_RATE_HZ = 1000.0  # the rate of the limit check (the Panda's control rate)
_MIN_PATH_POINTS = 2001
_MAX_PATH_POINTS = 20001  # IK grid of at most this many poses (about 0.7 s); between them, a C2 spline
_MAX_CHECK_ROWS = 2_000_000  # a longer trajectory is checked at a lower rate
_MODELS = threading.local()  # one Panda model per thread: exports never queue behind each other


def shared_model() -> PandaModel:
    """This thread's PandaModel (its Pinocchio and MuJoCo buffers are not safe to share between threads)."""
    model = getattr(_MODELS, "model", None)
    if model is None:
        model = _MODELS.model = PandaModel()
    return model


@dataclass(frozen=True)
class Unreachable:
    """The first exported sample whose pose the Panda cannot reach.

    Attributes:
        index: the row of the exported trajectory.
        t: its time [s].
        position: its placed tool position [m].
    """

    index: int
    t: float
    position: tuple[float, float, float]

    def as_dict(self) -> dict:
        return {"index": self.index, "t": self.t, "position": list(self.position)}

    def describe(self) -> str:
        x, y, z = self.position
        return f"sample {self.index} (t = {self.t:.3f} s) at ({x:.3f}, {y:.3f}, {z:.3f}) m is out of the Panda's reach"


@dataclass(frozen=True)
class RobotTrajectory:
    """A trajectory ready for the robot.

    Attributes:
        columns: the trajectory CSV columns, each shape (k,): t, x..az, (qw..wz), and q1..q7
            when every sample is reachable and joints were asked for.
        joint_velocities: Shape (k, 7) [rad/s], or None without joints.
        joint_accelerations: Shape (k, 7) [rad/s^2], or None without joints.
        time_law: the timing used (with its stretch factor).
        ratios: peak |value| / limit of every quantity (finite differences at >= 1 kHz).
        placement: the placement applied.
        first_unreachable: the first sample out of reach, or None.
        joint_path: the joint path on the IK grid of u (the poses reached), shape (m, 7) [rad], or
            None without joints.
    """

    columns: dict[str, np.ndarray]
    joint_velocities: np.ndarray | None
    joint_accelerations: np.ndarray | None
    time_law: TimeLaw
    ratios: LimitRatios
    placement: Placement
    first_unreachable: Unreachable | None
    joint_path: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return self.time_law.duration

    @property
    def has_joints(self) -> bool:
        return "q1" in self.columns

    @property
    def joint_positions(self) -> np.ndarray | None:
        """Shape (k, 7), q1..q7 [rad] (what execute_joint_trajectory takes with columns["t"]), or None."""
        if not self.has_joints:
            return None
        return np.column_stack([self.columns[f"q{k}"] for k in range(1, 8)])

    def report(self) -> dict:
        """The export's part of the optimization report: time_law, duration_s, limit_ratios, ..."""
        return {
            "time_law": self.time_law.name.value,
            "duration_s": float(self.time_law.duration),
            "time_stretch": float(self.time_law.stretch),
            "limit_ratios": self.ratios.as_dict(),
            "limits_exceeded": self.ratios.exceeded,
            "limiting": self.ratios.limiting(),
            "placement": self.placement.to_dict(),
            "first_unreachable": None if self.first_unreachable is None else self.first_unreachable.as_dict(),
            "n_trajectory_samples": int(len(self.columns["t"])),
        }


class _Path:
    """The placed Cartesian path and the joint path as functions of u."""

    def __init__(self, result, placement: Placement) -> None:
        self.position = result.position.spline
        self.orientation = None if result.orientation is None else result.orientation
        self.placement = placement
        demo = result.demonstration
        u = demo.u
        if len(u) < _MIN_PATH_POINTS:
            u = np.union1d(u, np.linspace(0.0, 1.0, _MIN_PATH_POINTS))
        elif len(u) > _MAX_PATH_POINTS:  # a long, densely sampled demonstration: every k-th sample
            u = u[np.unique(np.linspace(0, len(u) - 1, _MAX_PATH_POINTS).round().astype(int))]
        self.u = u
        self.home_rotation = None  # the ready pose's tool orientation, kept when none was taught (follow)
        self.q_spline = None
        self.unreachable_u: float | None = None
        self.ik = None
        self._length: np.ndarray | None = None

    def follow(self, model: PandaModel) -> None:
        """The joint path: minimum-norm IK on the grid, then a C2 spline in u (or the first pose out of reach)."""
        self.home_rotation = model.tool_pose(PANDA_HOME)[1]
        ik = follow_path(model, self.points(self.u), self.rotations(self.u))
        self.ik = ik
        if ik.complete:
            self.q_spline = scipy.interpolate.CubicSpline(self.u, ik.q, axis=0)
        else:
            self.unreachable_u = float(self.u[ik.first_unreachable])

    def points(self, u: np.ndarray, derivative: int = 0) -> np.ndarray:
        values = self.position.evaluate(u, derivative)
        return self.placement.points(values) if derivative == 0 else self.placement.vectors(values)

    def rotations(self, u: np.ndarray) -> np.ndarray:
        if self.orientation is None:
            return np.broadcast_to(self.home_rotation, (len(u), 3, 3))
        from app.splines.orientation import quaternions_from_rotation_vectors, rotation_matrices

        quat = quaternions_from_rotation_vectors(self.orientation.result.spline.evaluate(u), self.orientation.reference)
        return self.placement.rotations(rotation_matrices(quat))

    def length(self) -> np.ndarray:
        """Shape (m,): path length from the start at self.u [m], a rotation counting ROTATION_LENGTH per rad
        (Simpson's rule on each interval)."""
        if self._length is not None:
            return self._length
        u = self.u
        middle = 0.5 * (u[1:] + u[:-1])

        def rate(v: np.ndarray) -> np.ndarray:
            linear = np.linalg.norm(self.points(v, 1), axis=1)
            return linear + ROTATION_LENGTH * np.linalg.norm(self.angular_rate(v), axis=1)

        ends = rate(u)
        steps = np.diff(u) / 6.0 * (ends[1:] + 4.0 * rate(middle) + ends[:-1])
        self._length = np.r_[0.0, np.cumsum(steps)]
        return self._length

    def angular_rate(self, u: np.ndarray) -> np.ndarray:
        """Shape (k, 3): d(angle)/du of the tool in the world frame [rad] (zero without orientation)."""
        if self.orientation is None:
            return np.zeros((len(u), 3))
        from app.splines.orientation import angular_velocity

        spline = self.orientation.result.spline
        omega = angular_velocity(spline.evaluate(u), spline.evaluate(u, 1), self.orientation.reference)
        return self.placement.vectors(omega)


def _time_law(path: _Path, options: ExportConfig, demo) -> TimeLaw:
    name = options.time_law
    if name is TimeLawName.DEMONSTRATION:
        return demonstration_law(demo.t[0], demo.duration)
    if name is TimeLawName.SCALED:
        return TimeLaw(TimeLawName.SCALED, 0.0, demo.duration)
    joint_path = path.q_spline(path.u) if path.q_spline is not None else np.zeros((len(path.u), 0))
    if name is TimeLawName.CONSTANT_SPEED:
        return constant_speed_law(path.u, joint_path, path.points(path.u), path.length(), PANDA_LIMITS, options.speed)
    return time_optimal_law(path.u, joint_path, path.points(path.u), PANDA_LIMITS)


def _export_rate(options: ExportConfig, demo) -> float:
    """The export's rate [Hz]: the one asked for, else the demonstration's mean rate."""
    return options.rate_hz or (demo.n_samples - 1) / demo.duration


def _check_sizes(path: _Path, options: ExportConfig, demo) -> None:
    """Refuse, from the parameters and the path alone, an export whose time law or rows would be too large.

    The duration is known exactly for the demonstration's timing and bounded below for the others:
    ``scaled`` only stretches the demonstration's, ``constant-speed`` moves along the path length at
    most at ``speed``. Rows are duration x rate (at the demonstration's own samples: their count).
    The limits are MAX_TIMED_SECONDS for a re-timed law and MAX_EXPORT_ROWS for an export.

    Raises:
        InvalidParameterError: what is too large, and which speed or rate would fit.
    """
    name = options.time_law
    duration, advice = demo.duration, ""
    if name is TimeLawName.CONSTANT_SPEED:
        length = float(path.length()[-1])
        duration = length / options.speed
        if not duration <= MAX_TIMED_SECONDS:
            check_timed_duration(
                name,
                duration,
                f"choose a speed >= {_up(length / MAX_TIMED_SECONDS):g} m/s",
                f" ({length:.3g} m at {options.speed:.3g} m/s)",
            )
    elif name is TimeLawName.TIME_OPTIMAL:
        return  # bounded by the Panda's limits; checked on TOPP-RA's profile before it is tabulated
    if name is TimeLawName.DEMONSTRATION and options.rate_hz is None:
        return  # the demonstration's own samples (a file holds at most app.io.MAX_ROWS)
    rate = _export_rate(options, demo)
    if not 0 < rate <= MAX_RATE_HZ:
        return  # an invalid rate is refused with its own message when the samples are taken
    rows = np.floor(duration * rate + 1e-9) + 1
    if rows > MAX_EXPORT_ROWS:
        if name is TimeLawName.CONSTANT_SPEED:
            advice = f", or a speed >= {_up(options.speed * rows / MAX_EXPORT_ROWS):g} m/s"
        least = "at least " if name is not TimeLawName.DEMONSTRATION else ""
        raise InvalidParameterError(
            f"the export would last {least}{duration:.4g} s at {rate:.4g} Hz: {rows:.4g} rows, more than the "
            f"{MAX_EXPORT_ROWS} an export may have; choose a rate <= {_down((MAX_EXPORT_ROWS - 1) / duration):g} Hz"
            f"{advice}"
        )


def _down(value: float, digits: int = 3) -> float:
    """value rounded down to digits significant digits (a bound that still fits when shown)."""
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return float(np.floor(value / scale) * scale)


def _up(value: float, digits: int = 3) -> float:
    """value rounded up to digits significant digits."""
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return float(np.ceil(value / scale) * scale)


def _check(path: _Path, law: TimeLaw, rate_hz: float) -> LimitRatios:
    rate_hz = min(rate_hz, _MAX_CHECK_ROWS / max(law.duration, 1e-9))
    t = law.t_start + np.arange(int(np.floor(law.duration * rate_hz + 1e-9)) + 1) / rate_hz
    if law.t_start + law.duration - t[-1] > 1e-9:
        t = np.append(t, law.t_start + law.duration)
    u, _, _ = law.evaluate(t)
    q = path.q_spline(u) if path.q_spline is not None else None
    rotations = path.rotations(u) if path.orientation is not None else None
    return limit_ratios(t, path.points(u), q, rotations)


def robot_trajectory(result, options: ExportConfig | None = None, model: PandaModel | None = None) -> RobotTrajectory:
    """The export of an optimization result under a time law and a placement.

    Args:
        result: an app.splines OptimizationResult (its splines and demonstration are used).
        options: the time law, speed, rate, placement and whether to compute joints.
        model: the Panda; default: this thread's model (shared_model).

    Returns:
        The sampled trajectory with its limit ratios; without joints when out of reach.
    """
    options = options or ExportConfig()
    demo = result.demonstration
    path = _Path(result, options.placement)
    _check_sizes(path, options, demo)  # before the model, the IK, the time law and the samples
    if options.joints:
        path.follow(model or shared_model())
    law = _time_law(path, options, demo)
    check_rate = max(CHECK_RATE_HZ, options.rate_hz or 0.0)
    ratios = _check(path, law, check_rate)
    if law.name is not TimeLawName.DEMONSTRATION:
        for _ in range(6):  # FD ratios scale almost exactly with the stretch: one or two rounds
            factor = stretch_factor(ratios.values)
            if factor <= 1.0:
                break
            law = law.stretched(factor * 1.0005)
            ratios = _check(path, law, check_rate)
    if options.rate_hz is None and law.name is TimeLawName.DEMONSTRATION:
        times = demo.t
    else:
        rate = _export_rate(options, demo)
        if law.name is not TimeLawName.DEMONSTRATION:
            # A whole number of sample periods: the last sample is the end, at rest, one period after
            # the one before it (stretching by less than a period only lowers the ratios).
            periods = np.ceil(law.duration * rate - 1e-9)
            law = law.stretched(periods / (rate * law.duration))
            ratios = _check(path, law, check_rate)
        times = law.times(rate)
    columns, dq, ddq = _sample(path, law, times)
    unreachable = None
    if path.unreachable_u is not None:
        u, _, _ = law.evaluate(times)
        index = int(np.searchsorted(u, path.unreachable_u - 1e-12))
        index = min(index, len(times) - 1)
        position = (float(columns["x"][index]), float(columns["y"][index]), float(columns["z"][index]))
        unreachable = Unreachable(index, float(times[index]), position)
    return RobotTrajectory(
        columns, dq, ddq, law, ratios, options.placement, unreachable, None if path.ik is None else path.ik.q
    )


def _sample(path: _Path, law: TimeLaw, times: np.ndarray):
    u, du, ddu = law.evaluate(times)
    d1, d2 = path.points(u, 1), path.points(u, 2)
    columns = {"t": np.asarray(times, dtype=float)}
    position, velocity = path.points(u), d1 * du[:, None]
    acceleration = d2 * du[:, None] ** 2 + d1 * ddu[:, None]
    for prefix, values in (("", position), ("v", velocity), ("a", acceleration)):
        for axis, label in enumerate("xyz"):
            columns[prefix + label] = values[:, axis]
    if path.orientation is not None:
        from app.splines.orientation import quaternions_from_rotation_vectors

        reference = path.orientation.reference
        quat = path.placement.quaternions(
            quaternions_from_rotation_vectors(path.orientation.result.spline.evaluate(u), reference)
        )
        omega = path.angular_rate(u) * du[:, None]
        for axis, label in enumerate(("qw", "qx", "qy", "qz")):
            columns[label] = quat[:, axis]
        for axis, label in enumerate(("wx", "wy", "wz")):
            columns[label] = omega[:, axis]
    dq = ddq = None
    if path.q_spline is not None:
        q, q1, q2 = path.q_spline(u), path.q_spline(u, 1), path.q_spline(u, 2)
        dq = q1 * du[:, None]
        ddq = q2 * du[:, None] ** 2 + q1 * ddu[:, None]
        for k in range(7):
            columns[f"q{k + 1}"] = q[:, k]
    return columns, dq, ddq
