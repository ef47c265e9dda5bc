"""The samples of an export: a timed path's columns at given times, by the chain rule, and what the export holds.

Positions, velocities and accelerations of the tool (v = s' u_dot, a = s'' u_dot^2 + s' u_ddot), its
orientation and angular velocity when taught, and the joints when every pose was reached (the same
chain rule on q(u)); :class:`RobotTrajectory` holds them with the time law and its limit ratios.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.robot.limits import LimitRatios
from app.robot.placed_path import PlacedPath
from app.robot.placement import Placement
from app.robot.timing import TimeLaw

__all__ = ["RobotTrajectory", "Unreachable", "export_report", "sample_path"]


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
        return export_report(self.time_law, self.ratios, self.placement, self.first_unreachable, rows) | self.findings


def export_report(law: TimeLaw, ratios: LimitRatios, placement: Placement, unreachable, rows: int) -> dict:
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


def sample_path(path: PlacedPath, law: TimeLaw, times: np.ndarray):
    """The export's columns at times [s] (shape (k,)), and the joint velocities and accelerations
    (shape (k, 7), or None without joints)."""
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
