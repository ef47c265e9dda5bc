"""Reach decided by the robot itself: the first demonstration sample whose placed pose the IK cannot reach.

The samples, placed in the robot's frame, are followed by the same minimum-norm IK as the exports
(app.robot.ik.follow_path: from the ready pose's nearest start, each pose from the one before), on
at most MAX_REACH_POSES of them, evenly spread; when it stops, the samples between the last pose it
reached and the first it could not are followed one by one, so the sample named is the first one
out of reach along the path, not only the grid's. Without a taught orientation the tool keeps the
ready pose's (pointing down), as the exports do.
"""

from __future__ import annotations

import numpy as np

from app.robot.ik import follow_path
from app.robot.model import PANDA_HOME, PandaModel
from app.robot.placement import Placement

__all__ = ["MAX_REACH_POSES", "first_unreachable_sample", "samples_out_of_reach"]

MAX_REACH_POSES = 1500  # poses of the first pass (about 0.1 s); then the samples of one gap


def _rotations(model: PandaModel, quaternions: np.ndarray | None, placement: Placement, n: int) -> np.ndarray:
    if quaternions is None:
        return np.broadcast_to(model.tool_pose(PANDA_HOME)[1], (n, 3, 3))
    from scipy.spatial.transform import Rotation

    placed = placement.quaternions(quaternions)
    return Rotation.from_quat(placed[:, [1, 2, 3, 0]]).as_matrix()


def first_unreachable_sample(
    model: PandaModel, positions: np.ndarray, quaternions: np.ndarray | None = None, placement: Placement | None = None
) -> int | None:
    """The index of the first sample the Panda cannot reach at the placement, or None when it reaches all.

    Args:
        positions: Shape (n, 3), the demonstration's tool positions [m] (before placement).
        quaternions: Shape (n, 4), its orientations (w, x, y, z), or None.
        placement: where the demonstration goes in the robot's frame (default: as recorded).
    """
    placement = placement or Placement()
    points = placement.points(np.asarray(positions, dtype=float))
    n = len(points)
    rotations = _rotations(model, quaternions, placement, n)
    grid = np.unique(np.linspace(0, n - 1, min(n, MAX_REACH_POSES)).round().astype(int))
    ik = follow_path(model, points[grid], rotations[grid])
    if ik.complete:
        return None
    k = ik.first_unreachable
    if k == 0:
        return int(grid[0])
    between = np.arange(grid[k - 1] + 1, grid[k] + 1)
    finer = follow_path(model, points[between], rotations[between], ik.q[k - 1])
    return int(between[finer.first_unreachable]) if finer.first_unreachable is not None else int(grid[k])


def samples_out_of_reach(
    model: PandaModel, positions: np.ndarray, quaternions: np.ndarray | None = None, placement: Placement | None = None
) -> int:
    """How many samples lie from the first one out of reach on (0 when the Panda reaches them all).

    Args: as :func:`first_unreachable_sample`.
    """
    first = first_unreachable_sample(model, positions, quaternions, placement)
    return 0 if first is None else len(positions) - first
