"""Inverse kinematics of the Panda tool for whole trajectories (Pinocchio)."""

from __future__ import annotations

import numpy as np

from app.errors import TeachingError
from app.robot.model import PANDA_HOME, PandaModel

__all__ = ["IkError", "orientation_error", "solve_ik", "trajectory_ik"]


class IkError(TeachingError):
    """A pose of the trajectory is out of the robot's reach."""


def orientation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector of target @ current^T [rad]: the rotation that takes current to target (world frame)."""
    import pinocchio as pin

    return pin.log3(target @ current.T)


def solve_ik(
    model: PandaModel,
    position: np.ndarray,
    rotation: np.ndarray | None,
    q_start: np.ndarray,
    tolerance: float = 1e-6,
    max_iterations: int = 100,
    damping: float = 1e-8,
) -> tuple[np.ndarray, float]:
    """Damped least-squares IK from q_start, inside the joint limits.

    Args:
        position: Shape (3,), tool position [m].
        rotation: Shape (3, 3), tool rotation, or None to solve position only.
        q_start: Shape (7,), the initial guess (the previous sample's solution keeps continuity).
        tolerance: stop when the position error [m] and orientation error [rad] are below it.

    Returns:
        The configuration and the final pose error (max of position [m] and angle [rad]).
    """
    lower, upper = model.lower_limits + 1e-4, model.upper_limits - 1e-4
    middle = 0.5 * (lower + upper)
    q = np.clip(np.asarray(q_start, dtype=float), lower, upper)
    error_norm = np.inf
    for iteration in range(max_iterations):
        p, R, J = model.tool_pose_and_jacobian(q)
        if rotation is None:
            error = position - p
            J = J[:3]
        else:
            error = np.concatenate([position - p, orientation_error(rotation, R)])
        error_norm = float(np.max(np.abs(error)))
        if error_norm < tolerance:
            break
        JJt = J @ J.T + damping * np.eye(J.shape[0])
        step = J.T @ np.linalg.solve(JJt, error)
        if iteration == 0:
            # Secondary task in the null space, once per sample: drift away from the joint limits.
            null = np.eye(7) - np.linalg.pinv(J) @ J
            step += null @ (0.02 * (middle - q) / (upper - lower))
        largest = np.max(np.abs(step))
        if largest > 0.2:  # no big jumps: keeps the solution on the same branch
            step *= 0.2 / largest
        q = np.clip(q + step, lower, upper)
    return q, error_norm


def trajectory_ik(
    model: PandaModel,
    positions: np.ndarray,
    rotations: np.ndarray | None = None,
    q_start: np.ndarray | None = None,
    tolerance: float = 1e-6,
) -> np.ndarray:
    """Joint trajectory following a tool trajectory, each sample warm-started from the previous.

    Args:
        positions: Shape (n, 3) [m].
        rotations: Shape (n, 3, 3), or None to keep the orientation of the first IK solution.
        q_start: initial guess for the first sample (default: the Panda's ready pose).

    Returns:
        Shape (n, 7) [rad].

    Raises:
        IkError: a sample cannot be reached to 0.1 mm.
    """
    q = PANDA_HOME.copy() if q_start is None else np.asarray(q_start, dtype=float)
    if rotations is None:
        _, home_rotation = model.tool_pose(PANDA_HOME)
        rotations = np.broadcast_to(home_rotation, (len(positions), 3, 3))
    out = np.empty((len(positions), 7))
    previous = q
    for k, (position, rotation) in enumerate(zip(positions, rotations, strict=True)):
        guess = q + (q - previous) if k > 1 else q  # constant-velocity prediction
        previous = q
        # The first sample may be far from the initial guess: give it more iterations.
        q, error = solve_ik(model, position, rotation, guess, tolerance, max_iterations=100 if k else 2000)
        if error > 1e-4:
            raise IkError(
                f"sample {k} at {np.round(position, 3).tolist()} m is out of reach (IK error {error * 1e3:.2f} mm); "
                "keep the path inside the Panda's workspace"
            )
        out[k] = q
    return out
