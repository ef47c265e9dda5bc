"""The robot-ready trajectory: optimized path -> placement -> time law -> samples -> IK -> limits.

One function, :func:`robot_trajectory`, composes every export (CSV, MCAP, the report's
``time_law``, ``duration_s`` and ``limit_ratios``) from an optimization result:

1. the optimized Cartesian path s(u), u in [0, 1], and its orientation when taught (else the tool
   keeps the ready pose's orientation, pointing down);
2. placement in the robot's base frame (rotation about z, translation);
3. the joint path q(u): minimum-norm IK (app.robot.ik) on a uniform grid of u with 16 points per
   knot span of the optimized splines (at least 2,001 and at most 20,001 points: the joint path
   follows the splines' resolution, not the demonstration's sampling; between grid points a C2
   cubic spline in u, whose tool pose stays within 2 um of the path on the samples);
4. the time law u(t) (app.robot.timing), stretched when a limit would be exceeded;
5. limit ratios by finite differences at 1 kHz of the timing;
6. samples at the export rate, with derivatives by the chain rule
   (v = s' u_dot, a = s'' u_dot^2 + s' u_ddot, the same for q).

Steps 1-5 depend on the result, the placement and the time law only: :func:`timed_path` computes
them once (a :class:`TimedPath`), and :meth:`TimedPath.trajectory` / :meth:`TimedPath.blocks`
sample it at any rate (a re-timed law is stretched to a whole number of sample periods, which only
divides its derivative ratios by c, c^2, c^3: nothing is recomputed per rate). :meth:`TimedPath.blocks`
yields the samples a block of rows at a time, so an export's memory does not grow with its rows.

When a pose of the path is out of the Panda's reach (after placement), the Cartesian trajectory
is still exported, without joints; ``first_unreachable`` names the first sample out of reach
(the grid point where the IK stopped, refined between its neighbours).

The joint path is checked for collisions on its grid (app.robot.collisions: the Panda with itself
and with the table z = 0): the report's ``collisions`` is empty, or names the first exported sample
at or after the first colliding pose, its time and the pair in contact.

Every size is checked before the work that allocates it (:func:`_check_sizes`, before the IK):
the export's rows (duration x rate, MAX_EXPORT_ROWS) and a re-timed law's duration
(MAX_TIMED_SECONDS; for ``constant-speed`` estimated as path length / speed). The IK grid and the
limit check's grid are bounded by construction (_MAX_PATH_POINTS, _MAX_CHECK_ROWS).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate

from app.errors import InvalidParameterError
from app.robot.collisions import Collision, CollisionChecker
from app.robot.config import ExportConfig
from app.robot.cruise import slowdowns
from app.robot.ik import follow_path
from app.robot.limits import PANDA_LIMITS, LimitRatios, PandaLimits, sampled_ratios
from app.robot.model import PANDA_HOME, PandaModel
from app.robot.placement import Placement
from app.robot.timing import (
    MAX_TIMED_SECONDS,
    TimeLaw,
    TimeLawName,
    check_timed_duration,
    constant_speed_law,
    demonstration_law,
    scaled_law,
    stretch_factor,
    time_optimal_law,
)
from app.splines.sampling import MAX_EXPORT_ROWS, MAX_RATE_HZ, sample_count

__all__ = [
    "RobotTrajectory",
    "TimedPath",
    "Unreachable",
    "check_export_size",
    "joint_path",
    "path_bytes",
    "robot_trajectory",
    "shared_model",
    "timed_path",
]

CHECK_RATE_HZ = 1000.0  # the rate of the limit check (the Panda's control rate)
_MIN_PATH_POINTS = 2001
_MAX_PATH_POINTS = 20001  # IK grid of at most this many poses (about 0.7 s); between them, a C2 spline
_POINTS_PER_SPAN = 16  # IK grid points per knot span of the optimized splines (interpolation error ~1 um)
_REFINE_POINTS = 33  # IK points between the last grid point reached and the first one out of reach
_MAX_CHECK_ROWS = 2_000_000  # a longer trajectory is checked at a lower rate
CHECK_BLOCK = 100_000  # samples of the limit check computed at a time
BLOCK_ROWS = 10_000  # rows sampled (and written) at a time by TimedPath.blocks
RETIMED_SHARE = 0.99
"""A law re-timed for the limits keeps its finite-difference ratios at 1 kHz below this share of each
limit: the whole-period stretch of an export rate changes the differences by a fraction of a percent."""
_MODELS = threading.local()  # one Panda model per thread: exports never queue behind each other


def shared_model() -> PandaModel:
    """This thread's PandaModel (its Pinocchio and MuJoCo buffers are not safe to share between threads)."""
    model = getattr(_MODELS, "model", None)
    if model is None:
        model = _MODELS.model = PandaModel()
    return model


def _collision_checker(model: PandaModel) -> CollisionChecker:
    """This thread's collision model of the Panda (built once a thread, as shared_model)."""
    checker = getattr(_MODELS, "checker", None)
    if checker is None:
        checker = _MODELS.checker = CollisionChecker(model)
    return checker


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
        findings: the report's ``collisions`` (empty, or the first colliding sample, its time and pair)
            and, for a constant-speed law, its ``slowdowns`` (app.robot.cruise).
    """

    columns: dict[str, np.ndarray]
    joint_velocities: np.ndarray | None
    joint_accelerations: np.ndarray | None
    time_law: TimeLaw
    ratios: LimitRatios
    placement: Placement
    first_unreachable: Unreachable | None
    joint_path: np.ndarray | None = None
    findings: dict = field(default_factory=dict)

    @property
    def collisions(self) -> list[dict]:
        return self.findings.get("collisions", [])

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
        rows = len(self.columns["t"])
        return _report(self.time_law, self.ratios, self.placement, self.first_unreachable, rows) | self.findings


class _Path:
    """The placed Cartesian path and the joint path as functions of u."""

    def __init__(self, result, placement: Placement) -> None:
        self.position = result.position.spline
        self.orientation = None if result.orientation is None else result.orientation
        self.placement = placement
        splines = [self.position] + ([self.orientation.result.spline] if self.orientation is not None else [])
        spans = max(spline.n_control_points - spline.degree for spline in splines)
        count = int(np.clip(_POINTS_PER_SPAN * spans + 1, _MIN_PATH_POINTS, _MAX_PATH_POINTS))
        self.u = np.linspace(0.0, 1.0, count)
        self.home_rotation = None  # the ready pose's tool orientation, kept when none was taught (follow)
        self.q_spline = None
        self.unreachable_u: float | None = None
        self.collision: Collision | None = None  # the first colliding grid pose (index into u)
        self.ik = None
        self._length: tuple[np.ndarray, np.ndarray] | None = None

    def follow(self, model: PandaModel) -> None:
        """The joint path: minimum-norm IK on the grid, then a C2 spline in u (or the first pose out of reach)."""
        self.home_rotation = model.tool_pose(PANDA_HOME)[1]
        ik = follow_path(model, self.points(self.u), self.rotations(self.u))
        self.ik = ik
        if ik.complete:
            self.q_spline = scipy.interpolate.CubicSpline(self.u, ik.q, axis=0)
            self.collision = _collision_checker(model).first_collision(ik.q)
            return
        k = ik.first_unreachable
        self.unreachable_u = float(self.u[k])
        if k > 0:  # the first pose out of reach lies between the last grid point reached and this one
            between = np.linspace(self.u[k - 1], self.u[k], _REFINE_POINTS)[1:]
            finer = follow_path(model, self.points(between), self.rotations(between), ik.q[k - 1])
            if finer.first_unreachable is not None:
                self.unreachable_u = float(between[finer.first_unreachable])

    def points(self, u: np.ndarray, derivative: int = 0) -> np.ndarray:
        values = self.position.evaluate(u, derivative)
        return self.placement.points(values) if derivative == 0 else self.placement.vectors(values)

    def rotations(self, u: np.ndarray) -> np.ndarray:
        if self.orientation is None:
            return np.broadcast_to(self.home_rotation, (len(u), 3, 3))
        from app.splines.orientation import quaternions_from_rotation_vectors, rotation_matrices

        quat = quaternions_from_rotation_vectors(self.orientation.result.spline.evaluate(u), self.orientation.reference)
        return self.placement.rotations(rotation_matrices(quat))

    def length(self) -> tuple[np.ndarray, np.ndarray]:
        """Shapes (m,), (m,): the tool's path length [m] and its rotation angle [rad] from the start at
        self.u (Simpson's rule on each interval)."""
        if self._length is not None:
            return self._length
        u = self.u
        middle = 0.5 * (u[1:] + u[:-1])

        def integral(rate) -> np.ndarray:
            ends = rate(u)
            return np.r_[0.0, np.cumsum(np.diff(u) / 6.0 * (ends[1:] + 4.0 * rate(middle) + ends[:-1]))]

        linear = integral(lambda v: np.linalg.norm(self.points(v, 1), axis=1))
        angle = integral(lambda v: np.linalg.norm(self.angular_rate(v), axis=1))
        self._length = (linear, angle)
        return self._length

    def angular_rate(self, u: np.ndarray) -> np.ndarray:
        """Shape (k, 3): d(angle)/du of the tool in the world frame [rad] (zero without orientation)."""
        if self.orientation is None:
            return np.zeros((len(u), 3))
        from app.splines.orientation import angular_velocity

        spline = self.orientation.result.spline
        omega = angular_velocity(spline.evaluate(u), spline.evaluate(u, 1), self.orientation.reference)
        return self.placement.vectors(omega)


def _time_law(path: _Path, options: ExportConfig, demo, limits: PandaLimits = PANDA_LIMITS) -> TimeLaw:
    name = options.time_law
    if name is TimeLawName.DEMONSTRATION:
        return demonstration_law(demo.t[0], demo.duration)
    if name is TimeLawName.SCALED:
        ends = np.linalg.norm(path.points(np.array([0.0, 1.0]), 1), axis=1) / demo.duration
        return scaled_law(demo.duration, float(ends[0]), float(ends[1]))
    joint_path = path.q_spline(path.u) if path.q_spline is not None else np.zeros((len(path.u), 0))
    if name is TimeLawName.CONSTANT_SPEED:
        linear, angle = path.length()
        return constant_speed_law(path.u, joint_path, path.points(path.u), linear, limits, options.speed, angle)
    return time_optimal_law(path.u, joint_path, path.points(path.u), limits)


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
        length = float(path.length()[0][-1])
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


def check_export_size(result, options: ExportConfig) -> None:
    """Refuse an export too large for its parameters (rows, a re-timed law's duration) before any IK.

    Args:
        result: an app.splines OptimizationResult.
        options: the export (its rate included).

    Raises:
        InvalidParameterError: as :func:`_check_sizes`.
    """
    _check_sizes(_Path(result, options.placement), options, result.demonstration)


def _down(value: float, digits: int = 3) -> float:
    """value rounded down to digits significant digits (a bound that still fits when shown)."""
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return float(np.floor(value / scale) * scale)


def _up(value: float, digits: int = 3) -> float:
    """value rounded up to digits significant digits."""
    scale = 10.0 ** (np.floor(np.log10(value)) - digits + 1)
    return float(np.ceil(value / scale) * scale)


def _check(path: _Path, law: TimeLaw, rate_hz: float, limits: PandaLimits = PANDA_LIMITS) -> LimitRatios:
    """The limit ratios of a timing at rate_hz (lower for a very long law): the larger of the samples'
    finite differences and their exact derivatives (app.robot.limits.sampled_ratios), computed a block
    of CHECK_BLOCK samples at a time (blocks overlap by the 3 samples a jerk needs), so its memory
    does not grow with the law's duration."""
    rate_hz = min(rate_hz, _MAX_CHECK_ROWS / max(law.duration, 1e-9))
    count = int(np.floor(law.duration * rate_hz + 1e-9)) + 1
    end = law.t_start + law.duration
    extra = end - (law.t_start + (count - 1) / rate_hz) > 1e-9  # the end itself, one short step after
    total = count + int(extra)
    values, per_joint = None, None
    for start in range(0, max(total - 3, 1), CHECK_BLOCK):
        stop = min(start + CHECK_BLOCK + 3, total)
        t = law.t_start + np.arange(start, min(stop, count)) / rate_hz
        if extra and stop == total:
            t = np.append(t, end)
        columns, dq, ddq = _sample(path, law, t)
        u = law.evaluate(t)[0]
        q = path.q_spline(u) if path.q_spline is not None else None
        rotations, omega = None, None
        if path.orientation is not None:
            rotations, omega = path.rotations(u), np.c_[columns["wx"], columns["wy"], columns["wz"]]
        position, velocity, acceleration = (np.c_[tuple(columns[p + k] for k in "xyz")] for p in ("", "v", "a"))
        block = sampled_ratios(t, position, velocity, acceleration, q, dq, ddq, rotations, omega, limits)
        if values is None:
            values, per_joint = dict(block.values), block.per_joint.copy()
        else:
            values = {k: max(v, block.values[k]) if not np.isnan(v) else v for k, v in values.items()}
            per_joint = np.fmax(per_joint, block.per_joint) if not np.isnan(per_joint).all() else per_joint
    return LimitRatios(values, per_joint)


def _slowed(ratios: LimitRatios, factor: float) -> LimitRatios:
    """The ratios of the same timing stretched by factor >= 1: derivatives of order k divided by factor^k."""
    if factor == 1.0:
        return ratios
    order = {"velocity": 1, "acceleration": 2, "jerk": 3}
    values = {
        key: value if key == "position" else value / factor ** order[key.replace("cartesian_", "")]
        for key, value in ratios.values.items()
    }
    per_joint = ratios.per_joint / (factor ** np.arange(4.0))[:, None]
    return LimitRatios(values, per_joint)


@dataclass(frozen=True)
class TimedPath:
    """The robot's part of one optimization under one placement and time law, computed once.

    The IK on the path's grid, the time law (stretched to meet the limits) and its limit ratios at
    1 kHz; sampled at any rate by :meth:`trajectory` and :meth:`blocks` without recomputing them.

    Attributes:
        options: the export it was computed for (``rate_hz`` is not used: every rate samples it).
        law: the time law before a rate's whole-period stretch.
        ratios: its limit ratios (finite differences at 1 kHz).
    """

    path: _Path
    law: TimeLaw
    ratios: LimitRatios
    options: ExportConfig
    demo: object  # the Demonstration
    slowdowns: list | None = None  # constant-speed only: where the cruise is slower, and why (app.robot.cruise)

    @property
    def placement(self) -> Placement:
        return self.options.placement

    @property
    def has_joints(self) -> bool:
        return self.path.q_spline is not None

    @property
    def nbytes(self) -> int:
        """About the memory it holds of its own [bytes]: the law's table (the joint path is shared)."""
        return 4096 + (0 if self.law.table is None else int(self.law.table.x.nbytes * 5))

    def _at(self, rate_hz: float | None) -> tuple[TimeLaw, LimitRatios]:
        """The law and its ratios at a rate (None: the demonstration's own samples, or its mean rate)."""
        law = self.law
        if law.name is TimeLawName.DEMONSTRATION:
            return law, self.ratios
        rate = rate_hz or (self.demo.n_samples - 1) / self.demo.duration
        # A whole number of sample periods: the last sample is the end, at rest, one period after
        # the one before it (stretching by less than a period only lowers the ratios).
        factor = np.ceil(law.duration * rate - 1e-9) / (rate * law.duration)
        return law.stretched(factor), _slowed(self.ratios, max(float(factor), 1.0))

    def _rate(self, rate_hz: float | None) -> float | None:
        if rate_hz is None and self.law.name is TimeLawName.DEMONSTRATION:
            return None
        return rate_hz or (self.demo.n_samples - 1) / self.demo.duration

    def rows(self, rate_hz: float | None = None) -> int:
        """The samples of the export at a rate (refused beyond MAX_EXPORT_ROWS, before any allocation)."""
        rate = self._rate(rate_hz)
        if rate is None:
            return len(self.demo.t)
        law, _ = self._at(rate_hz)
        return sample_count(law.duration, rate)

    def _times(self, law: TimeLaw, rate: float | None, start: int, stop: int) -> np.ndarray:
        if rate is None:
            return self.demo.t[start:stop]
        return law.t_start + np.arange(start, stop) / rate

    def _first_row(self, law: TimeLaw, rate: float | None, rows: int, u_target: float) -> tuple[int, float, float]:
        """The first exported sample whose u >= u_target (the last one if none): row, t, u (a bisection)."""
        target = u_target - 1e-12
        low, high = 0, rows - 1
        while low < high:
            middle = (low + high) // 2
            if law.evaluate(self._times(law, rate, middle, middle + 1))[0][0] >= target:
                high = middle
            else:
                low = middle + 1
        t = self._times(law, rate, low, low + 1)
        return low, float(t[0]), float(law.evaluate(t)[0][0])

    def _unreachable(self, law: TimeLaw, rate: float | None, rows: int) -> Unreachable | None:
        """The first exported sample at or after the first pose out of reach (no samples kept)."""
        if self.path.unreachable_u is None:
            return None
        row, t, u = self._first_row(law, rate, rows, self.path.unreachable_u)
        position = self.path.points(np.array([u]))[0]
        return Unreachable(row, t, (float(position[0]), float(position[1]), float(position[2])))

    def _findings(self, law: TimeLaw, rate: float | None, rows: int) -> dict:
        """The report's ``collisions`` and, for a constant-speed law, its ``slowdowns``."""
        found = {"collisions": self._collisions(law, rate, rows)}
        if self.slowdowns is not None:
            found["slowdowns"] = self.slowdowns
        return found

    def _collisions(self, law: TimeLaw, rate: float | None, rows: int) -> list[dict]:
        """The report's ``collisions``: empty, or the first exported sample at or after the first colliding pose."""
        hit = self.path.collision
        if hit is None:
            return []
        row, t, u = self._first_row(law, rate, rows, float(self.path.u[hit.index]))
        position = [float(v) for v in self.path.points(np.array([u]))[0]]
        return [{"index": row, "t": t, "pair": list(hit.pair), "depth_m": hit.depth, "position": position}]

    def report(self, rate_hz: float | None = None) -> dict:
        """The export's part of the report at a rate (what RobotTrajectory.report gives), without sampling it."""
        rate = self._rate(rate_hz)
        law, ratios = self._at(rate_hz)
        rows = self.rows(rate_hz)
        unreachable = self._unreachable(law, rate, rows)
        return _report(law, ratios, self.placement, unreachable, rows) | self._findings(law, rate, rows)

    def blocks(self, rate_hz: float | None = None, rows: int | None = None):
        """The samples at a rate, ``rows`` (BLOCK_ROWS) at a time: (columns, dq, ddq) per block, as
        RobotTrajectory holds them."""
        rows = rows or BLOCK_ROWS
        rate = self._rate(rate_hz)
        law, _ = self._at(rate_hz)
        total = self.rows(rate_hz)
        for start in range(0, total, rows):
            yield _sample(self.path, law, self._times(law, rate, start, min(start + rows, total)))

    def trajectory(self, rate_hz: float | None = None) -> RobotTrajectory:
        """The whole sampled trajectory at a rate (None: the demonstration's samples under its own law)."""
        rate = self._rate(rate_hz)
        law, ratios = self._at(rate_hz)
        rows = self.rows(rate_hz)
        columns, dq, ddq = _sample(self.path, law, self._times(law, rate, 0, rows))
        unreachable = self._unreachable(law, rate, rows)
        joint_path = None if self.path.ik is None else self.path.ik.q
        findings = self._findings(law, rate, rows)
        return RobotTrajectory(columns, dq, ddq, law, ratios, self.placement, unreachable, joint_path, findings)


def _report(law: TimeLaw, ratios: LimitRatios, placement: Placement, unreachable, rows: int) -> dict:
    return {
        "time_law": law.name.value,
        "duration_s": float(law.duration),
        "time_stretch": float(law.stretch),
        "limit_ratios": ratios.as_dict(),
        "limits_exceeded": ratios.exceeded,
        "limiting": ratios.limiting(),
        "placement": placement.to_dict(),
        "first_unreachable": None if unreachable is None else unreachable.as_dict(),
        "n_trajectory_samples": int(rows),
    }


def joint_path(result, placement: Placement, joints: bool = True, model: PandaModel | None = None) -> _Path:
    """The placed path with its joint path (the IK on the path's grid), shared by every time law.

    Args:
        joints: compute the joint path (False: the Cartesian path only, no IK).
    """
    path = _Path(result, placement)
    if joints:
        path.follow(model or shared_model())
    return path


def path_bytes(path: _Path) -> int:
    """About the memory a joint path holds [bytes] (its grid, IK configurations and their spline)."""
    return int(path.u.nbytes * 8 + (0 if path.ik is None else path.ik.q.nbytes * 5)) + 4096


def timed_path(
    result,
    options: ExportConfig | None = None,
    model: PandaModel | None = None,
    path: _Path | None = None,
    limits: PandaLimits = PANDA_LIMITS,
) -> TimedPath:
    """The robot's part of an export: placement, IK, time law and limit ratios (rate-independent).

    Args:
        result: an app.splines OptimizationResult (its splines and demonstration are used).
        options: the time law, speed, placement and whether to compute joints; its rate is only
            used to refuse an export too large before the IK (``_check_sizes``).
        model: the Panda; default: this thread's model (shared_model).
        path: the result's :func:`joint_path` at the same placement and joints, if it is known already
            (the IK is then not run again).
        limits: the limits the time laws keep and the ratios are of (default the Panda's).
    """
    options = options or ExportConfig()
    demo = result.demonstration
    if path is None:
        path = _Path(result, options.placement)
        _check_sizes(path, options, demo)  # before the model, the IK, the time law and the samples
        if options.joints:
            path.follow(model or shared_model())
    else:
        _check_sizes(path, options, demo)
    law = _time_law(path, options, demo, limits)
    ratios = _check(path, law, CHECK_RATE_HZ, limits)
    retimed = law.name in (TimeLawName.TIME_OPTIMAL, TimeLawName.CONSTANT_SPEED) or not ratios.within_limits
    if law.name is not TimeLawName.DEMONSTRATION and retimed:
        for _ in range(6):  # FD ratios scale almost exactly with the stretch: one or two rounds
            factor = stretch_factor({k: v / RETIMED_SHARE for k, v in ratios.values.items()})
            if factor <= 1.0:
                break
            law = law.stretched(factor * 1.0005)
            ratios = _check(path, law, CHECK_RATE_HZ, limits)
    rate_free = ExportConfig(options.time_law, options.speed, options.placement, None, options.joints)
    slow = slowdowns(path, law, options.speed, limits) if law.name is TimeLawName.CONSTANT_SPEED else None
    return TimedPath(path, law, ratios, rate_free, demo, slow)


def robot_trajectory(
    result, options: ExportConfig | None = None, model: PandaModel | None = None, limits: PandaLimits = PANDA_LIMITS
) -> RobotTrajectory:
    """The export of an optimization result under a time law and a placement, at its rate.

    Args:
        result: an app.splines OptimizationResult (its splines and demonstration are used).
        options: the time law, speed, rate, placement and whether to compute joints.
        model: the Panda; default: this thread's model (shared_model).
        limits: the limits the time laws keep (default the Panda's; app.robot.franka.robot_limits for a
            robot on libfranka 0.21).

    Returns:
        The sampled trajectory with its limit ratios; without joints when out of reach.
    """
    options = options or ExportConfig()
    return timed_path(result, options, model, limits=limits).trajectory(options.rate_hz)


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
