"""Time laws: when the tool passes each point of the optimized path (paper 000 names the
constant-speed and minimum-time laws besides the demonstration's own timing).

A time law is the map t -> u(t) from time [s] to the spline parameter u in [0, 1], increasing.
- ``demonstration``: u = (t - t_0) / (t_n - t_0), the demonstration's timing (eq. 20), pauses kept.
- ``scaled``: the demonstration's timing stretched by the smallest factor c >= 1 that brings every
  limit ratio to <= 1 (eased in and out of rest when the demonstration moves at its ends);
  stretching time by c divides velocities by c, accelerations by c^2 and
  jerks by c^3, so c = max(1, r_v, sqrt(r_a), cbrt(r_j)) over the joint and Cartesian ratios.
- ``time-optimal``: the minimum-time timing under the joint velocity and acceleration limits and
  per-axis Cartesian velocity and acceleration bounds (limit / sqrt(3), so that the norm stays
  within the limit), by TOPP-RA (Pham and Pham, IEEE T-RO 2018; the toppra package), on the
  joint path as a function of u. TOPP-RA's path acceleration is bang-bang; it is smoothed by two
  box filters of 20 ms in time (jerk then stays finite), and the jerk is checked: if a ratio is
  still above 1 the timing is stretched as ``scaled`` does.
- ``constant-speed``: the tool's linear speed along its path is constant (default 0.1 m/s),
  starting, stopping and slowing down for sharp turns at 0.5 m/s^2 (then smoothed as the
  time-optimal law); its rotation follows within its own limits (2.5 rad/s, 25 rad/s^2).
  Computed as the time-optimal law with the path length and the rotation angle as two
  more coordinates, bounded by the speed and the rotation limit.

Every re-timed law starts at t = 0, at rest.

Sizes are bounded before anything is allocated: a TOPP-RA law lasts at most MAX_TIMED_SECONDS
(checked on its phase-plane profile, whose size is the path grid's, before the law is tabulated),
and its table has at most MAX_TABLE_ROWS samples (longer laws get a coarser table). Callers that
can estimate a duration earlier (a constant speed along a known path length) check it with
:func:`check_timed_duration` before any work.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import scipy.interpolate
import scipy.ndimage

from app.errors import InvalidParameterError
from app.splines.sampling import MAX_EXPORT_ROWS, MAX_RATE_HZ

__all__ = [
    "DEFAULT_SPEED",
    "MAX_TABLE_ROWS",
    "MAX_TIMED_SECONDS",
    "TIME_LAWS",
    "TimeLaw",
    "TimeLawName",
    "check_timed_duration",
    "constant_speed_law",
    "demonstration_law",
    "scaled_law",
    "stretch_factor",
    "time_law_name",
    "time_optimal_law",
]

DEFAULT_SPEED = 0.1  # [m/s], constant-speed law
RAMP_ACCELERATION = 0.5  # [m/s^2], change of speed of the constant-speed law (start, stop, turns)
SMOOTHING_SECONDS = 0.01  # [s], width of each box filter on TOPP-RA laws (jerk ratio ~0.5, ~5 % longer)
TABLE_STEP = 5e-4  # [s], sampling of re-timed laws before their C2 interpolation
AT_REST_SPEED = 1e-3  # [m/s]: a tool this slow at a demonstration's end is at rest there
LIMIT_SHARE = 0.95  # share of each limit that TOPP-RA may use (room for the smoothing)
MAX_TIMED_SECONDS = MAX_EXPORT_ROWS / MAX_RATE_HZ
"""[s] (2,500 s), the longest time-optimal or constant-speed law: the longest trajectory an export at
the top rate can hold. A slower timing would be refused at export anyway, after the work."""
MAX_TABLE_ROWS = 1_000_000  # samples of a TOPP-RA law's table (about 190 MB while it is built)


class TimeLawName(StrEnum):
    """The time laws of the export."""

    DEMONSTRATION = "demonstration"
    SCALED = "scaled"
    TIME_OPTIMAL = "time-optimal"
    CONSTANT_SPEED = "constant-speed"


TIME_LAWS = tuple(law.value for law in TimeLawName)


def time_law_name(value: TimeLawName | str) -> TimeLawName:
    """The time law of a name, with a clear error listing the valid names."""
    try:
        return TimeLawName(value)
    except ValueError:
        raise InvalidParameterError(f"unknown time law {value!r}; valid: {', '.join(TIME_LAWS)}") from None


@dataclass(frozen=True)
class TimeLaw:
    """t -> u(t), increasing from u(t_start) = 0 to u(t_start + duration) = 1.

    Attributes:
        name: the time law.
        t_start: the first time [s] (the demonstration's t_0 for ``demonstration``, else 0).
        duration: [s].
        table: None for a linear law; else a C2 cubic spline u(tau) through samples of the law, over
            tau in [0, duration / scale].
        stretch: the factor the law was stretched by to meet the limits (1 when not needed).
        scale: the table's time scale: u(t) = table((t - t_start) / scale) (a stretched law keeps its
            table, so stretching costs nothing and is exact).
    """

    name: TimeLawName
    t_start: float
    duration: float
    table: scipy.interpolate.CubicSpline | None = None
    stretch: float = 1.0
    scale: float = 1.0

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """u, du/dt [1/s] and d2u/dt2 [1/s^2] at times t, each of shape (k,)."""
        t = np.asarray(t, dtype=float)
        if self.table is None:
            u = np.clip((t - self.t_start) / self.duration, 0.0, 1.0)
            return u, np.full_like(u, 1.0 / self.duration), np.zeros_like(u)
        c = self.scale
        tau = np.clip(t - self.t_start, 0.0, self.duration) / c
        u = np.clip(self.table(tau), 0.0, 1.0)
        return u, self.table(tau, 1) / c, self.table(tau, 2) / (c * c)

    def times(self, rate_hz: float) -> np.ndarray:
        """Sample times t_start, t_start + 1/rate, ... up to the end (app.splines.sample_times)."""
        from app.splines import sample_times

        return sample_times(self.t_start, self.duration, rate_hz)

    def stretched(self, factor: float) -> TimeLaw:
        """The same path timing slowed down by factor (>= 1): u_c(t) = u(t / factor).

        A tabulated law keeps its table under a new time scale (no new spline: the clamped cubic
        spline through the stretched samples is exactly the stretched spline)."""
        if factor <= 1.0:
            return self
        return TimeLaw(
            self.name, self.t_start, self.duration * factor, self.table, self.stretch * factor, self.scale * factor
        )


def demonstration_law(t0: float, duration: float) -> TimeLaw:
    """The demonstration's own timing, u = (t - t0) / duration (eq. 20)."""
    return TimeLaw(TimeLawName.DEMONSTRATION, float(t0), float(duration))


def scaled_law(duration: float, start_speed: float, end_speed: float) -> TimeLaw:
    """The demonstration's timing, to be stretched for the limits, starting and ending at rest.

    When the demonstration's tool already moves at its first or last sample (faster than
    AT_REST_SPEED), the law eases into and out of its timing: u_dot rises from 0 to 1/duration
    over a ramp of w = 1.5 v / RAMP_ACCELERATION (a smoothstep of the velocity, whose peak
    acceleration is 1.5 v / w) and falls back over the same ramp at the end; each ramp covers half
    its length of the timing, so the law lasts duration + w. Otherwise it is the linear law.

    Args:
        duration: the demonstration's duration [s].
        start_speed, end_speed: the tool's speed at the first and last sample [m/s].
    """
    if max(start_speed, end_speed) <= AT_REST_SPEED:
        return TimeLaw(TimeLawName.SCALED, 0.0, duration)
    ramps = [1.5 * v / RAMP_ACCELERATION if v > AT_REST_SPEED else 0.0 for v in (start_speed, end_speed)]
    ramps = [min(w, 0.5 * duration) for w in ramps]
    step = min(TABLE_STEP, duration / 1000.0)
    total = duration + 0.5 * (ramps[0] + ramps[1])
    tau = np.arange(0.0, total + step, step)
    tau[-1] = total

    def ease(x: np.ndarray) -> np.ndarray:  # smoothstep, 0 -> 1
        x = np.clip(x, 0.0, 1.0)
        return x * x * (3.0 - 2.0 * x)

    rate = np.ones_like(tau)
    if ramps[0] > 0:
        rate *= ease(tau / ramps[0])
    if ramps[1] > 0:
        rate *= ease((total - tau) / ramps[1])
    u = np.r_[0.0, np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(tau))]
    return _table_law(TimeLawName.SCALED, tau, u / u[-1])


def stretch_factor(ratios: dict[str, float]) -> float:
    """The smallest c >= 1 such that stretching time by c brings every derivative ratio to <= 1."""
    order = {"velocity": 1, "acceleration": 2, "jerk": 3}
    c = 1.0
    for key, value in ratios.items():
        if value is None or not np.isfinite(value) or key == "position":
            continue
        c = max(c, value ** (1.0 / order[key.replace("cartesian_", "")]))
    return c


def _table_law(name: TimeLawName, t: np.ndarray, u: np.ndarray) -> TimeLaw:
    u = np.maximum.accumulate(np.clip(u, 0.0, 1.0))
    u[0], u[-1] = 0.0, 1.0
    spline = scipy.interpolate.CubicSpline(t, u, bc_type=((1, 0.0), (1, 0.0)))  # at rest at both ends
    return TimeLaw(name, 0.0, float(t[-1]), spline)


def _invert(t_nodes: np.ndarray, u_nodes: np.ndarray, x_nodes: np.ndarray, times: np.ndarray) -> np.ndarray:
    """u at times for a phase-plane profile x = du/dt^2, linear in u between nodes (constant d2u/dt2)."""
    i = np.clip(np.searchsorted(t_nodes, times, side="right") - 1, 0, len(t_nodes) - 2)
    tau = times - t_nodes[i]
    du = np.diff(u_nodes)[i]
    a = (x_nodes[i + 1] - x_nodes[i]) / (2.0 * np.where(du > 0, du, 1.0))
    u = u_nodes[i] + np.sqrt(x_nodes[i]) * tau + 0.5 * a * tau**2
    return np.minimum(u, u_nodes[i + 1])


_SHORTER = {  # what shortens a TOPP-RA law that is too long
    TimeLawName.TIME_OPTIMAL: "the path is too long for one trajectory: split the demonstration",
    TimeLawName.CONSTANT_SPEED: "choose a higher speed, or split the demonstration",
}


def check_timed_duration(name: TimeLawName, duration: float, advice: str, cause: str = "") -> None:
    """Refuse a re-timed law that lasts (or would last at least) more than MAX_TIMED_SECONDS.

    Args:
        name: the time law, for the message.
        duration: its duration, or a lower bound of it (then ``cause`` says why) [s].
        advice: what would make it shorter, for the message.
        cause: how the lower bound was found, for the message ("" when duration is the law's own).

    Raises:
        InvalidParameterError: duration is over the bound (or not finite).
    """
    if not duration <= MAX_TIMED_SECONDS:
        least = "at least " if cause else ""
        raise InvalidParameterError(
            f"the {name.value} timing of this path{cause} would last {least}{duration:.4g} s, more than the "
            f"{MAX_TIMED_SECONDS:g} s a re-timed trajectory may last; {advice}"
        )


def _toppra_law(
    name: TimeLawName, u_path: np.ndarray, path_values: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray
) -> TimeLaw:
    """Minimum time along u under |d/dt path_values| <= velocity and |d2/dt2 path_values| <= acceleration
    (TOPP-RA), at rest at both ends, then smoothed by two box filters of SMOOTHING_SECONDS."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    path = toppra.SplineInterpolator(u_path, path_values)
    constraints = [
        toppra.constraint.JointVelocityConstraint(velocity),
        toppra.constraint.JointAccelerationConstraint(
            acceleration, discretization_scheme=toppra.constraint.DiscretizationType.Interpolation
        ),
    ]
    try:
        algorithm = toppra.algorithm.TOPPRA(constraints, path, gridpoints=u_path, solver_wrapper="seidel")
        algorithm.compute_parameterization(0.0, 0.0)
    except Exception as error:  # toppra raises plain exceptions
        raise InvalidParameterError(f"{name.value} parameterization failed: {error}") from error
    data = algorithm.problem_data
    if data.sd_vec is None or not np.all(np.isfinite(data.sd_vec)):
        raise InvalidParameterError(f"{name.value} parameterization failed: {data.return_code}")
    x = np.maximum(data.sd_vec, 0.0) ** 2
    du = np.diff(u_path)
    dt = 2.0 * du / (np.sqrt(x[1:]) + np.sqrt(x[:-1]))  # exact for constant d2u/dt2 per interval
    t_nodes = np.r_[0.0, np.cumsum(dt)]
    # The profile has the path grid's size; the table below has the duration's: check it first.
    check_timed_duration(name, float(t_nodes[-1]), _SHORTER[name])
    step = max(TABLE_STEP, float(t_nodes[-1]) / MAX_TABLE_ROWS)
    times = np.arange(0.0, t_nodes[-1] + step, step)
    u = _invert(t_nodes, u_path, x, np.minimum(times, t_nodes[-1]))
    width = max(1, int(round(SMOOTHING_SECONDS / step)))
    padded = np.r_[np.zeros(width), u, np.ones(2 * width)]
    for _ in range(2):  # two box filters: path acceleration continuous, jerk bounded
        padded = scipy.ndimage.uniform_filter1d(padded, width, mode="nearest")
    t_all = np.arange(len(padded)) * step
    moving = np.nonzero((padded > 1e-12) & (padded < 1.0 - 1e-12))[0]
    first, last = max(moving[0] - 1, 0), min(moving[-1] + 1, len(padded) - 1)
    return _table_law(name, t_all[first : last + 1] - t_all[first], padded[first : last + 1])


def _bounds(limits, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration bounds of the joints and of each Cartesian axis (limit / sqrt 3)."""
    root3 = np.sqrt(3.0)
    velocity = LIMIT_SHARE * np.r_[limits.dq_max[:n_joints], np.full(3, limits.translation[0] / root3)]
    acceleration = LIMIT_SHARE * np.r_[limits.ddq_max[:n_joints], np.full(3, limits.translation[1] / root3)]
    return velocity, acceleration


def time_optimal_law(u_path: np.ndarray, joint_path: np.ndarray, cartesian_path: np.ndarray, limits) -> TimeLaw:
    """Minimum-time timing along a path by TOPP-RA, smoothed for finite jerk.

    Args:
        u_path: Shape (m,), the path's grid of spline parameters, increasing from 0 to 1.
        joint_path: Shape (m, 7), the joint path at u_path [rad]; (m, 0) without joints.
        cartesian_path: Shape (m, 3), the tool positions at u_path [m].
        limits: a PandaLimits.

    Raises:
        InvalidParameterError: TOPP-RA found no parameterization (the cause is attached).
    """
    velocity, acceleration = _bounds(limits, joint_path.shape[1])
    return _toppra_law(TimeLawName.TIME_OPTIMAL, u_path, np.c_[joint_path, cartesian_path], velocity, acceleration)


def constant_speed_law(
    u_path: np.ndarray,
    joint_path: np.ndarray,
    cartesian_path: np.ndarray,
    path_length: np.ndarray,
    limits,
    speed: float = DEFAULT_SPEED,
    rotation_angle: np.ndarray | None = None,
) -> TimeLaw:
    """The tool at a constant linear speed along its path wherever the limits allow it.

    The speed along the path length is capped at ``speed`` and changes at most by
    RAMP_ACCELERATION, so the tool starts and stops smoothly and slows down only where another
    limit requires it (a sharp turn, a fast rotation); the rotation angle's rate is capped at the
    tool's rotation limits (speed and acceleration, with the same share as the other bounds). The
    rest is the time-optimal law's computation (TOPP-RA with the same joint and
    Cartesian bounds).

    Args:
        u_path, joint_path, cartesian_path: as for time_optimal_law.
        path_length: Shape (m,), the tool's path length from the start at u_path [m], non-decreasing.
        speed: the cruising speed [m/s].
        rotation_angle: Shape (m,), the tool's rotation angle from the start [rad], non-decreasing, or
            None (no taught orientation).
    """
    if not np.isfinite(speed) or speed <= 0:
        raise InvalidParameterError(f"speed must be a number > 0 m/s, got {speed}")
    if path_length[-1] <= 1e-9:
        raise InvalidParameterError("the path has no length: a constant-speed timing needs a moving tool")
    velocity, acceleration = _bounds(limits, joint_path.shape[1])
    values = np.c_[joint_path, cartesian_path, path_length]
    velocity, acceleration = np.r_[velocity, speed], np.r_[acceleration, RAMP_ACCELERATION]
    if rotation_angle is not None and rotation_angle[-1] > 1e-9:
        values = np.c_[values, rotation_angle]
        velocity = np.r_[velocity, LIMIT_SHARE * limits.rotation[0]]
        acceleration = np.r_[acceleration, LIMIT_SHARE * limits.rotation[1]]
    return _toppra_law(TimeLawName.CONSTANT_SPEED, u_path, values, velocity, acceleration)
