"""One Franka Panda description for MuJoCo (physics) and Pinocchio (kinematics and dynamics).

The description is the Panda URDF of the ``example-robot-data`` package from PyPI (installed with
the project, nothing is downloaded at run time). It is read once and adapted in memory: the two
finger joints are fixed (the teaching tool is a handle, the gripper does not move), and the
meshes point at the package's STL files, which MuJoCo, Pinocchio and the browser can all load.
MuJoCo and Pinocchio are built from the same adapted text, so they describe the same robot; a
test checks that they agree on the tool pose and Jacobian.
"""

from __future__ import annotations

import site
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from app.errors import TeachingError

__all__ = ["PANDA_HOME", "LinkMesh", "PandaModel", "panda_description_dir"]

# The Panda's "ready" configuration [rad]: tool pointing down in front of the robot.
PANDA_HOME = np.array([0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398])
TOOL_FRAME = "panda_hand_tcp"
# Reflected rotor inertia [kg m^2] and viscous damping [N m s/rad] of every arm joint, as in public
# MuJoCo Panda models (mujoco_menagerie franka_emika_panda: armature="0.1" damping="1"). The URDF has
# neither; without the armature, the light wrist makes Franka's joint impedance gains unstable at 1 kHz.
JOINT_ARMATURE = 0.1
JOINT_DAMPING = 1.0
JOINTS = tuple(f"panda_joint{k}" for k in range(1, 8))
_PACKAGE_PREFIX = "package://example-robot-data/robots/panda_description/"


class RobotModelError(TeachingError):
    """The robot description could not be found or loaded."""


def panda_description_dir() -> Path:
    """The ``panda_description`` folder installed by the example-robot-data package."""
    roots = [Path(p) for p in (*site.getsitepackages(), site.getusersitepackages(), *sys.path) if p]
    roots.append(Path(sys.prefix))
    for root in roots:
        candidate = root / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / "panda_description"
        if (candidate / "urdf" / "panda.urdf").is_file():
            return candidate
    raise RobotModelError(
        "the Panda description of the example-robot-data package was not found; install the project "
        "with `pip install -e .` (it depends on example-robot-data)"
    )


@dataclass(frozen=True)
class LinkMesh:
    """A mesh to draw: attached to a link, with its pose in the link frame.

    Attributes:
        link: the URDF link name (a Pinocchio frame).
        path: the STL file.
        position: Shape (3,), offset in the link frame [m].
        rpy: Shape (3,), roll-pitch-yaw of the mesh in the link frame [rad].
    """

    link: str
    path: Path
    position: np.ndarray
    rpy: np.ndarray


def _adapted_urdf(directory: Path) -> tuple[str, list[LinkMesh]]:
    tree = ET.parse(directory / "urdf" / "panda.urdf")
    root = tree.getroot()
    meshes: list[LinkMesh] = []
    for joint in root.iter("joint"):
        if joint.get("name", "").startswith("panda_finger_joint"):
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "dynamics", "mimic"):
                for child in joint.findall(tag):
                    joint.remove(child)
        elif joint.get("name", "") in JOINTS:
            for dynamics in joint.findall("dynamics"):
                dynamics.set("damping", str(JOINT_DAMPING))
    for link in root.iter("link"):
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                mesh = element.find("geometry/mesh")
                if mesh is None:
                    if kind == "collision":
                        link.remove(element)  # boxes of the fingers: not needed, no contacts are simulated
                    continue
                relative = mesh.get("filename", "").replace(_PACKAGE_PREFIX, "")
                stl = directory / relative.replace("visual/", "collision/").replace(".dae", ".stl")
                mesh.set("filename", str(stl))
                if kind == "visual":
                    origin = element.find("origin")
                    xyz = np.array((origin.get("xyz") if origin is not None else "0 0 0").split(), float)
                    rpy = np.array((origin.get("rpy") if origin is not None else "0 0 0").split(), float)
                    meshes.append(LinkMesh(link.get("name"), stl, xyz, rpy))
    return ET.tostring(root, encoding="unicode"), meshes


class PandaModel:
    """The Panda in MuJoCo and Pinocchio, from one description.

    Attributes:
        timestep: MuJoCo's physics step [s].
    """

    def __init__(self, timestep: float = 0.001) -> None:
        import mujoco
        import pinocchio as pin

        self._mujoco, self._pin = mujoco, pin
        self.timestep = timestep
        directory = panda_description_dir()
        self.urdf, self.meshes = _adapted_urdf(directory)
        try:
            self.pin_model = pin.buildModelFromXML(self.urdf)
        except Exception as error:  # pinocchio raises plain exceptions
            raise RobotModelError(f"Pinocchio could not read the Panda URDF: {error}") from error
        self.pin_model.armature[:] = JOINT_ARMATURE  # M(q) of Pinocchio then equals MuJoCo's
        self.pin_data = self.pin_model.createData()
        self.tool_frame = self.pin_model.getFrameId(TOOL_FRAME)
        self.mj_model = self._build_mujoco()
        self.mj_data = mujoco.MjData(self.mj_model)
        self.tool_site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, "tool")

    def mujoco_spec(self, contacts: bool = False):
        """The Panda as a MuJoCo spec from the one description: the implicit integrator at the physics step,
        the joints' armature, and contacts on every geom or on none. The simulation, franka-sim's robot
        (app.robot.robot_sim) and the collision check (app.robot.collisions) start from it."""
        mujoco = self._mujoco
        try:
            spec = mujoco.MjSpec.from_string(self.urdf)
        except Exception as error:
            raise RobotModelError(f"MuJoCo could not read the Panda URDF: {error}") from error
        spec.option.timestep = self.timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        for joint in spec.joints:
            if joint.name in JOINTS:
                joint.armature = JOINT_ARMATURE
        for geom in spec.geoms:
            geom.contype = geom.conaffinity = int(contacts)
        return spec

    def _build_mujoco(self):
        mujoco = self._mujoco
        spec = self.mujoco_spec()  # no contacts: the arm moves in free space, teaching is contact-free
        # The tool frame, placed on link 7 exactly where Pinocchio puts it.
        frame = self.pin_model.frames[self.tool_frame]
        parent = self.pin_model.names[frame.parentJoint]
        body = spec.body(parent.replace("joint", "link"))
        placement = frame.placement
        quat = self._pin.Quaternion(placement.rotation).coeffs()  # x, y, z, w
        body.add_site(name="tool", pos=placement.translation, quat=[quat[3], quat[0], quat[1], quat[2]])
        efforts = self.effort_limits
        for name, effort in zip(JOINTS, efforts, strict=True):
            actuator = spec.add_actuator(name=f"motor_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            actuator.ctrlrange = [-effort, effort]
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            actuator.gainprm[0] = 1.0
        try:
            return spec.compile()
        except Exception as error:
            raise RobotModelError(f"MuJoCo could not compile the Panda: {error}") from error

    @cached_property
    def effort_limits(self) -> np.ndarray:
        """Shape (7,), joint torque limits [N m] (87 for joints 1-4, 12 for 5-7)."""
        return np.asarray(self.pin_model.effortLimit, dtype=float).copy()

    @cached_property
    def lower_limits(self) -> np.ndarray:
        return np.asarray(self.pin_model.lowerPositionLimit, dtype=float).copy()

    @cached_property
    def upper_limits(self) -> np.ndarray:
        return np.asarray(self.pin_model.upperPositionLimit, dtype=float).copy()

    # Pinocchio side -------------------------------------------------------------------------

    def tool_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool position [m] (3,) and rotation (3, 3) in the base frame."""
        pin = self._pin
        pin.framesForwardKinematics(self.pin_model, self.pin_data, q)
        placement = self.pin_data.oMf[self.tool_frame]
        return placement.translation.copy(), placement.rotation.copy()

    def tool_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Shape (6, 7): [linear; angular] velocity of the tool in the base frame per joint rate."""
        pin = self._pin
        return pin.computeFrameJacobian(
            self.pin_model, self.pin_data, q, self.tool_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).copy()

    def tool_pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tool position, rotation and Jacobian (6, 7) from one kinematics pass."""
        pin = self._pin
        pin.computeJointJacobians(self.pin_model, self.pin_data, q)
        pin.updateFramePlacements(self.pin_model, self.pin_data)
        placement = self.pin_data.oMf[self.tool_frame]
        J = pin.getFrameJacobian(self.pin_model, self.pin_data, self.tool_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return placement.translation.copy(), placement.rotation.copy(), J.copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q) [N m]."""
        return self._pin.computeGeneralizedGravity(self.pin_model, self.pin_data, q).copy()

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + g(q) [N m]."""
        return self._pin.nonLinearEffects(self.pin_model, self.pin_data, q, v).copy()

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """M(q) a + C(q, v) v + g(q) [N m] (RNEA)."""
        return self._pin.rnea(self.pin_model, self.pin_data, q, v, a).copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), shape (7, 7)."""
        M = self._pin.crba(self.pin_model, self.pin_data, q)
        return np.triu(M) + np.triu(M, 1).T

    def link_poses(self, q: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World position and rotation of every link that carries a mesh."""
        pin = self._pin
        pin.framesForwardKinematics(self.pin_model, self.pin_data, q)
        out = {}
        for mesh in self.meshes:
            placement = self.pin_data.oMf[self.pin_model.getFrameId(mesh.link)]
            out[mesh.link] = (placement.translation.copy(), placement.rotation.copy())
        return out

    # MuJoCo side ----------------------------------------------------------------------------

    def mujoco_tool_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tool position, rotation and 6x7 Jacobian computed by MuJoCo at configuration q."""
        mujoco = self._mujoco
        data = mujoco.MjData(self.mj_model)
        data.qpos[:] = q
        mujoco.mj_kinematics(self.mj_model, data)
        mujoco.mj_comPos(self.mj_model, data)
        jacp = np.zeros((3, self.mj_model.nv))
        jacr = np.zeros((3, self.mj_model.nv))
        mujoco.mj_jacSite(self.mj_model, data, jacp, jacr, self.tool_site)
        return (
            data.site_xpos[self.tool_site].copy(),
            data.site_xmat[self.tool_site].reshape(3, 3).copy(),
            np.vstack([jacp, jacr]),
        )
