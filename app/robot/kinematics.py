"""Inverse kinematics of the Panda tool: single poses (solve_ik) and whole trajectories (trajectory_ik).

Whole trajectories use the minimum-norm path IK of app.robot.ik (no self-motion, one start policy).
"""

from __future__ import annotations

import numpy as np

from app.robot.ik import IkError, bounded_step, follow_path
from app.robot.model import PANDA_HOME, PandaModel

__all__ = ["IkError", "demonstration_joints", "orientation_error", "solve_ik", "trajectory_ik"]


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
        q = bounded_step(q, step, lower, upper)
    return q, error_norm


def trajectory_ik(
    model: PandaModel,
    positions: np.ndarray,
    rotations: np.ndarray | None = None,
    q_start: np.ndarray | None = None,
    tolerance: float = 1e-6,
) -> np.ndarray:
    """Joint trajectory following a tool trajectory with the least joint motion (app.robot.ik).

    Args:
        positions: Shape (n, 3) [m].
        rotations: Shape (n, 3, 3), or None to keep the ready pose's orientation (tool down).
        q_start: the configuration at the first sample (default: the start policy of
            app.robot.ik.start_configuration, nearest the ready pose).
        tolerance: pose error [m, rad] at which a sample is reached.

    Returns:
        Shape (n, 7) [rad].

    Raises:
        IkError: a sample cannot be reached to 0.1 mm.
    """
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    if rotations is None:
        _, home_rotation = model.tool_pose(PANDA_HOME)
        rotations = np.broadcast_to(home_rotation, (len(positions), 3, 3))
    path = follow_path(model, positions, rotations, q_start, tolerance=tolerance)
    if not path.complete:
        k = path.first_unreachable
        raise IkError(
            f"sample {k} at {np.round(positions[k], 3).tolist()} m is out of reach; "
            "keep the path inside the Panda's workspace (or place it closer to the robot)"
        )
    return path.q


def demonstration_joints(model: PandaModel, demo, placement=None) -> np.ndarray:
    """The joint trajectory of a demonstration's own samples at a placement (trajectory_ik), shape (n, 7)."""
    from scipy.spatial.transform import Rotation

    from app.robot.placement import Placement

    placement = placement or Placement()
    rotations = None
    if demo.quaternion is not None:
        turned = placement.quaternions(demo.quaternion)
        rotations = Rotation.from_quat(turned[:, [1, 2, 3, 0]]).as_matrix()
    return trajectory_ik(model, placement.points(demo.position), rotations)
