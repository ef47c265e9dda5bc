"""The timed path: an optimization's robot part under one placement and time law, computed once.

Its time law u(t) (app.robot.timing), stretched when a limit would be exceeded, and the limit ratios by
finite differences at 1 kHz of the timing; :meth:`TimedPath.trajectory` and :meth:`TimedPath.blocks`
sample it at any rate (a re-timed law is stretched to a whole number of sample periods, which only
divides its derivative ratios by c, c^2, c^3: nothing is recomputed per rate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.robot.config import ExportConfig
from app.robot.cruise import slowdowns
from app.robot.export_samples import RobotTrajectory, Unreachable, export_report, sample_path
from app.robot.export_size import check_sizes
from app.robot.limits import PANDA_LIMITS, LimitRatios, PandaLimits, sampled_ratios
from app.robot.model import PandaModel
from app.robot.placed_path import PlacedPath, shared_model
from app.robot.placement import Placement
from app.robot.timing import (
    TimeLaw,
    TimeLawName,
    constant_speed_law,
    demonstration_law,
    scaled_law,
    stretch_factor,
    time_optimal_law,
)
from app.splines.sampling import sample_count

__all__ = ["BLOCK_ROWS", "CHECK_RATE_HZ", "TimedPath", "timed_path"]

CHECK_RATE_HZ = 1000.0  # the rate of the limit check (the Panda's control rate)
RETIME_CHECK_RATE_HZ = 2000.0
"""The rate of the check a law is re-timed by: twice the control rate, so that a peak of the exact
derivatives between two 1 kHz samples is seen (a time-optimal spiral's joint acceleration peaked at
1.079 of its limit between samples the 1 kHz check saw at 0.987; an export on another 1 kHz grid
showed 1.018 by finite differences)."""
_MAX_CHECK_ROWS = 2_000_000  # a longer trajectory is checked at a lower rate
CHECK_BLOCK = 100_000  # samples of the limit check computed at a time
BLOCK_ROWS = 10_000  # rows sampled (and written) at a time by TimedPath.blocks
RETIMED_SHARE = 0.99
"""A law re-timed for the limits keeps its finite-difference ratios at 1 kHz below this share of each
limit: the whole-period stretch of an export rate changes the differences by a fraction of a percent."""


def _time_law(path: PlacedPath, options: ExportConfig, demo, limits: PandaLimits = PANDA_LIMITS) -> TimeLaw:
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


def _check(path: PlacedPath, law: TimeLaw, rate_hz: float, limits: PandaLimits = PANDA_LIMITS) -> LimitRatios:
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
        columns, dq, ddq = sample_path(path, law, t)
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

    path: PlacedPath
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
        return export_report(law, ratios, self.placement, unreachable, rows) | self._findings(law, rate, rows)

    def blocks(self, rate_hz: float | None = None, rows: int | None = None):
        """The samples at a rate, ``rows`` (BLOCK_ROWS) at a time: (columns, dq, ddq) per block, as
        RobotTrajectory holds them."""
        rows = rows or BLOCK_ROWS
        rate = self._rate(rate_hz)
        law, _ = self._at(rate_hz)
        total = self.rows(rate_hz)
        for start in range(0, total, rows):
            yield sample_path(self.path, law, self._times(law, rate, start, min(start + rows, total)))

    def trajectory(self, rate_hz: float | None = None) -> RobotTrajectory:
        """The whole sampled trajectory at a rate (None: the demonstration's samples under its own law)."""
        rate = self._rate(rate_hz)
        law, ratios = self._at(rate_hz)
        rows = self.rows(rate_hz)
        columns, dq, ddq = sample_path(self.path, law, self._times(law, rate, 0, rows))
        unreachable = self._unreachable(law, rate, rows)
        joint_path = None if self.path.ik is None else self.path.ik.q
        findings = self._findings(law, rate, rows)
        return RobotTrajectory(columns, dq, ddq, law, ratios, self.placement, unreachable, joint_path, findings)


def timed_path(
    result,
    options: ExportConfig | None = None,
    model: PandaModel | None = None,
    path: PlacedPath | None = None,
    limits: PandaLimits = PANDA_LIMITS,
) -> TimedPath:
    """The robot's part of an export: placement, IK, time law and limit ratios (rate-independent).

    Args:
        result: an app.splines OptimizationResult (its splines and demonstration are used).
        options: the time law, speed, placement and whether to compute joints; its rate is only
            used to refuse an export too large before the IK (``check_sizes``).
        model: the Panda; default: this thread's model (shared_model).
        path: the result's :func:`joint_path` at the same placement and joints, if it is known already
            (the IK is then not run again).
        limits: the limits the time laws keep and the ratios are of (default the Panda's).
    """
    options = options or ExportConfig()
    demo = result.demonstration
    if path is None:
        path = PlacedPath(result, options.placement)
        check_sizes(path, options, demo)  # before the model, the IK, the time law and the samples
        if options.joints:
            path.follow(model or shared_model())
    else:
        check_sizes(path, options, demo)
    law = _time_law(path, options, demo, limits)
    rate = CHECK_RATE_HZ if law.name is TimeLawName.DEMONSTRATION else RETIME_CHECK_RATE_HZ
    ratios = _check(path, law, rate, limits)
    retimed = law.name in (TimeLawName.TIME_OPTIMAL, TimeLawName.CONSTANT_SPEED) or not ratios.within_limits
    if law.name is not TimeLawName.DEMONSTRATION and retimed:
        for _ in range(6):  # FD ratios scale almost exactly with the stretch: one or two rounds
            factor = stretch_factor({k: v / RETIMED_SHARE for k, v in ratios.values.items()})
            if factor <= 1.0:
                break
            law = law.stretched(factor * 1.0005)
            ratios = _check(path, law, rate, limits)
    rate_free = ExportConfig(options.time_law, options.speed, options.placement, None, options.joints)
    slow = slowdowns(path, law, options.speed, limits) if law.name is TimeLawName.CONSTANT_SPEED else None
    return TimedPath(path, law, ratios, rate_free, demo, slow)
