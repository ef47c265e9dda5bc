"""Collisions of a joint trajectory: the Panda with itself and with the table it stands on.

The check uses the Panda's collision meshes (the URDF's, the same MuJoCo model as the studio's
simulation with contacts switched on) and MuJoCo's narrow phase at each joint sample:

- self-collision between links that are not adjacent (MuJoCo skips a body and its parent; the
  base and the shoulder, which MuJoCo would still pair because the base is fixed to the world, are
  excluded explicitly: they are adjacent too). The hand and its fingers, welded to link 7, are part
  of that body (named panda_link7 in a pair);
- contact with the table: the plane z = 0 of the robot's base, which is also the floor the 3D
  scene draws. The base itself stands on it and is not counted.

A sample collides when two geoms touch or interpenetrate (MuJoCo's contact distance <= 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.robot.model import JOINTS, PandaModel

__all__ = ["TABLE", "Collision", "CollisionChecker"]

TABLE = "table"  # the name of the plane z = 0 in the collision model
HULL_VERTICES = 64  # vertices of each link's convex hull (MuJoCo collides convex hulls of meshes)


@dataclass(frozen=True)
class Collision:
    """The first colliding sample of a joint path.

    Attributes:
        index: its row in the joint samples checked.
        pair: the two bodies in contact (a link and ``table``, or two links).
        depth: how far they interpenetrate [m] (0 when they just touch).
    """

    index: int
    pair: tuple[str, str]
    depth: float


class CollisionChecker:
    """Self-collision and table contact of the Panda at joint samples (one MuJoCo model, reused)."""

    def __init__(self, model: PandaModel) -> None:
        import mujoco

        self._mujoco = mujoco
        spec = model.mujoco_spec(contacts=True)
        for geom in spec.geoms:
            geom.margin = 0.0
        for mesh in spec.meshes:
            mesh.maxhullvert = HULL_VERTICES
        self._add_fingers(spec, model)
        table = spec.worldbody.add_geom(name=TABLE, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1])
        table.contype, table.conaffinity = 1, 1
        exclude = spec.add_exclude()
        exclude.bodyname1, exclude.bodyname2 = "panda_link0", "panda_link1"
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._qpos = np.array([self.model.joint(name).qposadr[0] for name in JOINTS])

    @staticmethod
    def _add_fingers(spec, model: PandaModel) -> None:
        """The fingers' meshes on link 7 (MuJoCo fuses the fixed hand into it; the URDF's finger
        collision boxes are dropped by the model, so their visual meshes stand in for them)."""
        import mujoco
        from scipy.spatial.transform import Rotation

        poses = model.link_poses(np.zeros(7))
        base_p, base_r = poses["panda_link7"]
        for index, mesh in enumerate(m for m in model.meshes if m.link.endswith("finger")):
            link_p, link_r = poses[mesh.link]
            rotation = base_r.T @ link_r @ Rotation.from_euler("xyz", mesh.rpy).as_matrix()
            position = base_r.T @ (link_p + link_r @ mesh.position - base_p)
            name = f"finger{index}"
            spec.add_mesh(name=name, file=str(mesh.path))
            w_last = Rotation.from_matrix(rotation).as_quat()  # x, y, z, w
            geom = spec.body("panda_link7").add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=position,
                quat=[w_last[3], w_last[0], w_last[1], w_last[2]],
            )  # fmt: skip
            geom.contype, geom.conaffinity = 1, 1

    def _body(self, geom: int) -> str:
        if self.model.geom(geom).name == TABLE:
            return TABLE
        return self.model.body(self.model.geom_bodyid[geom]).name

    def contacts(self, q: np.ndarray) -> list[tuple[str, str, float]]:
        """Every pair in contact at one configuration q (7,) [rad], with its penetration depth [m]."""
        mujoco, data = self._mujoco, self.data
        data.qpos[self._qpos] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_collision(self.model, data)
        count = data.ncon
        if count == 0:
            return []
        dist, geoms = data.contact.dist[:count], data.contact.geom[:count]
        return [(self._body(a), self._body(b), float(-d)) for (a, b), d in zip(geoms, dist, strict=True) if d <= 0.0]

    def first_collision(self, q: np.ndarray) -> Collision | None:
        """The first of the joint samples q (k, 7) at which the Panda collides, or None."""
        for index, sample in enumerate(np.asarray(q, dtype=float)):
            found = self.contacts(sample)
            if found:
                a, b, depth = max(found, key=lambda c: c[2])
                return Collision(index, (a, b), depth)
        return None
