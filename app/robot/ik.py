"""Inverse kinematics along a whole tool path with the least joint motion (no self-motion).

Each sample's configuration is reached from the previous sample's by Newton steps of the
minimum-norm velocity solution, dq = J^+ e (Siciliano et al., Robotics, eq. 3.54, damped as in
Wampler's damped least squares), with e the 6-D pose error. The step is the smallest joint motion
that makes the tool move as asked, so nothing moves in the Jacobian's null space (the self-motion
of the redundant arm) except a joint-limit term: near a limit, the gradient of a barrier that is
zero on the middle 80 % of every joint's range is projected into the null space (eq. 3.55) and
scaled by the tool's step length, so it depends on the path, not on its timing. There is no
velocity prediction: a warm start that carries the previous step forward also carries its
null-space part, which then accumulates along the path.

Start configuration (one policy for every export): the configuration that reaches the path's
first pose and is nearest to the Panda's ready pose PANDA_HOME, found by Newton steps from
PANDA_HOME with the pull towards PANDA_HOME in the null space, until both the pose error and the
null-space pull vanish.

Self-motion of a joint path: sum over steps of |N(q_k) (q_k+1 - q_k)| with N = I - J^+ J the
projector onto the Jacobian's null space at q_k [rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import TeachingError
from app.robot.limits import PANDA_LIMITS
from app.robot.model import PANDA_HOME, PandaModel

__all__ = [
    "IkError",
    "PathIk",
    "damped_least_squares_path",
    "follow_path",
    "self_motion",
    "start_configuration",
]

REACH_TOLERANCE = 1e-4  # [m] and [rad]: a pose reached no closer than this is out of reach
_CONVERGED = 1e-9  # [m] and [rad]
_LIMIT_MARGIN = 1e-4  # [rad] inside the joint limits
_BARRIER_ZONE = 0.1  # fraction of each joint's range, at both ends, where the limit term acts
_BARRIER_GAIN = 2.0  # [rad] of null-space motion per [m] of tool path, at a limit
_ROTATION_LENGTH = 0.1  # [m] per [rad]: how a rotation counts in a tool step's length
_DIAGONAL = np.diag_indices(6)


class IkError(TeachingError):
    """A pose of the trajectory is out of the robot's reach."""


@dataclass(frozen=True)
class PathIk:
    """The joint path that follows a tool path.

    Attributes:
        q: Shape (m, 7) [rad], the configurations of the samples reached, m <= n; all n when the
            whole path is within reach.
        n_samples: n, the samples of the tool path.
        first_unreachable: index of the first sample out of reach, None when every one is reached.
        max_pose_error: the largest pose error of the samples reached [m, rad].
    """

    q: np.ndarray
    n_samples: int
    first_unreachable: int | None
    max_pose_error: float

    @property
    def complete(self) -> bool:
        """Every sample is reached."""
        return self.first_unreachable is None


def _error(p: np.ndarray, R: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """6-D pose error [m, rad]: position difference, and the rotation vector of rotation R^T.

    Near the solution the rotation vector is the vee of the skew part of rotation R^T (exact to
    second order, and much cheaper); beyond 60 degrees the exact logarithm is used.
    """
    M = rotation @ R.T
    error = np.empty(6)
    error[:3] = position - p
    if M[0, 0] + M[1, 1] + M[2, 2] > 2.0:
        error[3] = 0.5 * (M[2, 1] - M[1, 2])
        error[4] = 0.5 * (M[0, 2] - M[2, 0])
        error[5] = 0.5 * (M[1, 0] - M[0, 1])
    else:
        import pinocchio as pin

        error[3:] = pin.log3(M)
    return error


def _pose_error(model: PandaModel, q: np.ndarray, position: np.ndarray, rotation: np.ndarray):
    p, R, J = model.tool_pose_and_jacobian(q)
    return _error(p, R, position, rotation), J


def _min_norm_step(
    J: np.ndarray, error: np.ndarray, damping: float, projector: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """dq = J^T (J J^T + damping^2 I)^-1 e, and (when asked) the range projector J^+ J."""
    from scipy.linalg.lapack import dposv

    JJt = J @ J.T
    JJt[_DIAGONAL] += damping**2
    rhs = np.column_stack([error, J]) if projector else error
    _, solved, info = dposv(JJt, rhs)
    if info != 0:  # singular pose: fall back to the pseudo-inverse
        solved = np.linalg.pinv(JJt) @ rhs
    if not projector:
        return J.T @ solved, None
    return J.T @ solved[:, 0], J.T @ solved[:, 1:]


def _limit_gradient(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Direction away from the nearest limits, zero on the middle of the range, 1 at a limit."""
    zone = _BARRIER_ZONE * (upper - lower)
    push = np.clip((lower + zone - q) / zone, 0.0, None) - np.clip((q - (upper - zone)) / zone, 0.0, None)
    return push


def _limits(model: PandaModel) -> tuple[np.ndarray, np.ndarray]:
    lower = np.maximum(model.lower_limits, PANDA_LIMITS.q_min) + _LIMIT_MARGIN
    upper = np.minimum(model.upper_limits, PANDA_LIMITS.q_max) - _LIMIT_MARGIN
    return lower, upper


def start_configuration(
    model: PandaModel, position: np.ndarray, rotation: np.ndarray, max_iterations: int = 400
) -> tuple[np.ndarray, float]:
    """The configuration nearest PANDA_HOME that reaches a pose (the start policy of every export).

    Args:
        position: Shape (3,), tool position [m].
        rotation: Shape (3, 3), tool rotation.

    Returns:
        The configuration (7,) [rad] and its pose error (max of position [m] and angle [rad]).
    """
    lower, upper = _limits(model)
    q = PANDA_HOME.copy()
    error_norm = np.inf
    for iteration in range(max_iterations):
        # The pull towards PANDA_HOME acts in the null space; when it would push a joint past its
        # limit (the nearest solution lies on a limit), the last iterations are plain Newton steps.
        pulling = iteration < max_iterations - 100
        error, J = _pose_error(model, q, position, rotation)
        error_norm = float(np.max(np.abs(error)))
        step, range_projector = _min_norm_step(J, error, 1e-6)
        pull = (np.eye(7) - range_projector) @ (PANDA_HOME - q) if pulling else np.zeros(7)
        if error_norm < _CONVERGED and np.max(np.abs(pull)) < 1e-7:
            break
        step += 0.5 * pull
        largest = np.max(np.abs(step))
        if largest > 0.2:
            step *= 0.2 / largest
        q = np.clip(q + step, lower, upper)
    return q, error_norm


def follow_path(
    model: PandaModel,
    positions: np.ndarray,
    rotations: np.ndarray,
    q_start: np.ndarray | None = None,
    max_iterations: int = 30,
    damping: float = 1e-6,
    tolerance: float = 1e-6,
) -> PathIk:
    """Minimum-norm joint path following a tool path, stopping at the first pose out of reach.

    Args:
        positions: Shape (n, 3), tool positions [m].
        rotations: Shape (n, 3, 3), tool rotations.
        q_start: Shape (7,), the configuration at the first pose; default: start_configuration.
        max_iterations: Newton steps allowed per sample.
        damping: of the least-squares steps [m] (small: only guards against singular poses).
        tolerance: a sample is done when its pose error is below this [m, rad]. One Newton step
            from the previous sample usually gets there (its error is second order in the step).

    Returns:
        The joint path; q holds the samples before the first unreachable one.
    """
    positions = np.asarray(positions, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    n = len(positions)
    if positions.shape != (n, 3) or rotations.shape != (n, 3, 3) or n == 0:
        raise ValueError(
            f"positions (n, 3) and rotations (n, 3, 3) must match, got {positions.shape}, {rotations.shape}"
        )
    lower, upper = _limits(model)
    if q_start is None:
        q, error = start_configuration(model, positions[0], rotations[0])
        if error > REACH_TOLERANCE:
            return PathIk(np.empty((0, 7)), n, 0, 0.0)
    else:
        q = np.clip(np.asarray(q_start, dtype=float), lower, upper)
    out = np.empty((n, 7))
    worst = 0.0
    zone = _BARRIER_ZONE * (upper - lower)
    inner_lower, inner_upper = lower + zone, upper - zone
    p, R, J = model.tool_pose_and_jacobian(q)  # one kinematics pass per Newton step, reused by the next sample
    for k in range(n):
        error = _error(p, R, positions[k], rotations[k])
        error_norm = abs(error).max()
        for iteration in range(max_iterations):
            if error_norm < tolerance:
                break
            active = iteration == 0 and ((q < inner_lower).any() or (q > inner_upper).any())
            step, range_projector = _min_norm_step(J, error, damping, projector=active)
            if active:
                push = _limit_gradient(q, lower, upper)
                length = np.linalg.norm(error[:3]) + _ROTATION_LENGTH * np.linalg.norm(error[3:])
                step += _BARRIER_GAIN * length * (push - range_projector @ push)
            largest = abs(step).max()
            if largest > 0.2:
                step *= 0.2 / largest
            q = q + step
            if (q < lower).any() or (q > upper).any():
                q = np.clip(q, lower, upper)
            p, R, J = model.tool_pose_and_jacobian(q)
            error = _error(p, R, positions[k], rotations[k])
            error_norm = abs(error).max()
        if error_norm > REACH_TOLERANCE:
            return PathIk(out[:k].copy(), n, k, worst)
        worst = max(worst, float(error_norm))
        out[k] = q
    return PathIk(out, n, None, worst)


def self_motion(model: PandaModel, q: np.ndarray) -> float:
    """Sum over steps of |N(q_k) (q_k+1 - q_k)| [rad], N the projector on the Jacobian's null space.

    Args:
        q: Shape (m, 7), a joint path [rad].
    """
    total = 0.0
    for k in range(len(q) - 1):
        J = model.tool_jacobian(q[k])
        dq = q[k + 1] - q[k]
        total += float(np.linalg.norm(dq - np.linalg.pinv(J) @ (J @ dq)))
    return total


def damped_least_squares_path(
    model: PandaModel,
    positions: np.ndarray,
    rotations: np.ndarray,
    q_start: np.ndarray,
    damping: float = 1e-3,
    iterations: int = 50,
) -> np.ndarray:
    """Reference IK: plain damped least squares per sample, warm-started at the previous solution.

    No null-space term, no prediction: the baseline that the minimum-norm property is checked
    against (joint travel and self-motion).

    Returns:
        Shape (n, 7) [rad].
    """
    import pinocchio as pin

    q = np.asarray(q_start, dtype=float).copy()
    out = np.empty((len(positions), 7))
    for k, (position, rotation) in enumerate(zip(positions, rotations, strict=True)):
        for _ in range(iterations):
            p, R = model.tool_pose(q)
            error = np.concatenate([position - p, pin.log3(rotation @ R.T)])
            if np.max(np.abs(error)) < 1e-10:
                break
            J = model.tool_jacobian(q)
            q = q + J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), error)
        out[k] = q
    return out
