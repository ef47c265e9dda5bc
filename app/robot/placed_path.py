"""The placed Cartesian path of an optimization and its joint path: the IK on a grid of u, shared by every time law.

The path s(u), u in [0, 1], placed in the robot's base frame, with its orientation when taught (else the
tool keeps the ready pose's orientation, pointing down); the joint path q(u) is the minimum-norm IK
(app.robot.ik) on a uniform grid of u with 16 points per knot span of the optimized splines (at least
2,001 and at most 20,001 points), a C2 cubic spline in u between them, checked for collisions on the
grid (app.robot.collisions). When a pose is out of reach the IK stops there, refined between the grid
point reached and the first one out of reach.
"""

from __future__ import annotations

import threading

import numpy as np
import scipy.interpolate

from app.robot.collisions import Collision, CollisionChecker
from app.robot.ik import follow_path
from app.robot.model import PANDA_HOME, PandaModel
from app.robot.placement import Placement

__all__ = ["PlacedPath", "joint_path", "path_bytes", "shared_collision_checker", "shared_model"]

_MIN_PATH_POINTS = 2001
_MAX_PATH_POINTS = 20001  # IK grid of at most this many poses (about 0.7 s); between them, a C2 spline
_POINTS_PER_SPAN = 16  # IK grid points per knot span of the optimized splines (interpolation error ~1 um)
_REFINE_POINTS = 33  # IK points between the last grid point reached and the first one out of reach
_MODELS = threading.local()  # one Panda model per thread: exports never queue behind each other


def shared_model() -> PandaModel:
    """This thread's PandaModel (its Pinocchio and MuJoCo buffers are not safe to share between threads)."""
    model = getattr(_MODELS, "model", None)
    if model is None:
        model = _MODELS.model = PandaModel()
    return model


def shared_collision_checker(model: PandaModel) -> CollisionChecker:
    """This thread's collision model of the Panda (built once a thread, as shared_model)."""
    checker = getattr(_MODELS, "checker", None)
    if checker is None:
        checker = _MODELS.checker = CollisionChecker(model)
    return checker


class PlacedPath:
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
            self.collision = shared_collision_checker(model).first_collision(ik.q)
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


def joint_path(result, placement: Placement, joints: bool = True, model: PandaModel | None = None) -> PlacedPath:
    """The placed path with its joint path (the IK on the path's grid), shared by every time law.

    Args:
        joints: compute the joint path (False: the Cartesian path only, no IK).
    """
    path = PlacedPath(result, placement)
    if joints:
        path.follow(model or shared_model())
    return path


def path_bytes(path: PlacedPath) -> int:
    """About the memory a joint path holds [bytes] (its grid, IK configurations and their spline)."""
    return int(path.u.nbytes * 8 + (0 if path.ik is None else path.ik.q.nbytes * 5)) + 4096
