"""The Panda, the task scene and the virtual hand in the 3D scene.

The Panda is drawn with the visual meshes of its description (example-robot-data's COLLADA files,
with their materials, read by trimesh with pycollada), one frame per link moved from the joint
angles; the grey collision meshes stay with the physics.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.gui.scene import COLOURS, PRECISION_STOPS, rpy_to_wxyz, wxyz_from_matrix
from app.robot import PandaModel
from app.synthetic import OBSTACLE_COURSE, TILTED_WELDING_POINTS

__all__ = ["RobotView", "visual_mesh_glb", "ZONE_COLOURS"]

ZONE_COLOURS = {
    "red": tuple(int(c) for c in PRECISION_STOPS[2]),
    "yellow": tuple(int(c) for c in PRECISION_STOPS[1]),
    "free": COLOURS["zone_free"],
}
HAND_SCALE_LOCKED = 0.2  # larger handles when only translation is offered
HAND_SCALE_FREE = 0.13
VISUAL_FACES_KEPT = 0.2  # of the COLLADA meshes' triangles (about 27,000 of 134,000 for the arm)
# A joint step below this is not drawn: 1e-6 rad moves the flange 1 um at the arm's 0.9 m reach, far under a
# pixel. At rest the simulation's angles still change in their last bits every tick (1e-19 rad measured);
# sending those would make every tab redraw the scene at the tick rate while nothing moves.
DRAWN_JOINT_STEP_RAD = 1e-6


def visual_mesh_glb(collision_mesh: Path, keep: float = VISUAL_FACES_KEPT) -> bytes:
    """The link's visual mesh (COLLADA, with its materials' colours) as binary glTF.

    The COLLADA meshes have 134,000 triangles in all, more than a browser without a GPU draws
    smoothly; each part is reduced by quadric decimation to ``keep`` of its triangles and keeps its
    material's base colour.

    Args:
        collision_mesh: the link's collision STL; its visual twin is ``../visual/<link>.dae``.
        keep: fraction of each part's triangles kept (parts under 400 triangles are kept whole).
    """
    import trimesh

    visual = collision_mesh.parent.parent / "visual" / collision_mesh.with_suffix(".dae").name
    source = visual if visual.is_file() else collision_mesh  # a description without visuals: the STL
    scene = trimesh.load(source, force="scene")
    for name, part in list(scene.geometry.items()):
        if len(part.faces) < 400:
            continue
        colour = getattr(getattr(part.visual, "material", None), "baseColorFactor", None)
        part = part.copy()
        part.merge_vertices(merge_tex=True, merge_norm=True)  # COLLADA repeats vertices per face: weld them first
        reduced = part.simplify_quadric_decimation(percent=1.0 - keep)
        if colour is not None:
            reduced.visual = trimesh.visual.ColorVisuals(reduced, face_colors=np.asarray(colour, np.uint8))
        scene.geometry[name] = reduced
    with io.BytesIO() as buffer:
        scene.export(buffer, file_type="glb")
        return buffer.getvalue()


@dataclass
class RobotView:
    """The Panda's link frames, the task scene and the virtual-hand gizmo.

    Args:
        server: the viser server (the scene is shared by every tab).
        model: the Panda.
        q: Shape (7,), the configuration drawn first [rad].
        hand_position: Shape (3,), where the gizmo starts [m].
        hand_wxyz: Shape (4,), its orientation.
    """

    server: object
    model: PandaModel

    def build(self, q: np.ndarray, hand_position: np.ndarray, hand_wxyz: np.ndarray) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        self.server.initial_camera.position = (1.35, -0.95, 0.85)
        self.server.initial_camera.look_at = (0.45, 0.0, 0.25)
        scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, position=(0.4, 0.0, 0.0))
        self.links = {}
        self.drawn_q: np.ndarray | None = None
        glb_cache: dict[Path, bytes] = {}
        for mesh in self.model.meshes:
            frame = scene.add_frame(f"/robot/{mesh.link}", show_axes=False)
            if mesh.path not in glb_cache:
                glb_cache[mesh.path] = visual_mesh_glb(mesh.path)
            scene.add_glb(
                f"/robot/{mesh.link}/mesh", glb_cache[mesh.path], position=mesh.position, wxyz=rpy_to_wxyz(mesh.rpy)
            )
            self.links[mesh.link] = frame
        self.update(q)
        self._task_scene()
        self.hand = scene.add_transform_controls(
            "/hand",
            scale=HAND_SCALE_LOCKED,
            disable_rotations=True,
            position=hand_position,
            wxyz=hand_wxyz,
        )

    def _task_scene(self) -> None:
        """The obstacle course's waypoints and accuracy zones (paper 000 Fig. 9), the welding points.

        Drawn hidden: each task is shown with the recordings of that task only (:meth:`show_task`).
        """
        scene = self.server.scene
        points = np.array([p for p, _ in OBSTACLE_COURSE])
        course = [
            scene.add_icosphere(
                f"/task/waypoint_{k}", radius=0.008, color=ZONE_COLOURS[zone], position=point, visible=False
            )
            for k, (point, zone) in enumerate(OBSTACLE_COURSE)
        ]
        segments = np.stack([points[:-1], points[1:]], axis=1)
        colours = np.array([ZONE_COLOURS[z] for _, z in OBSTACLE_COURSE[1:]], np.uint8)[:, None, :].repeat(2, axis=1)
        course.append(scene.add_line_segments("/task/course", segments, colours, thickness=0.002, visible=False))
        welding = [
            scene.add_frame(
                f"/task/welding_{name}",
                axes_length=0.04,
                axes_radius=0.002,
                position=TILTED_WELDING_POINTS[name],
                wxyz=rpy_to_wxyz(np.array([np.pi + tilt, 0.0, 0.0])),
                visible=False,
            )
            for name, tilt in (("left", 0.5), ("right", -0.5))  # Fig. 14: the tool tilts +-0.5 rad about x
        ]
        self.tasks = {"obstacle_course": course, "tilted_welding": welding}
        self.task_shown: str | None = None
        self.task_visible = True

    def show_task(self, recording_id: str | None = None, visible: bool | None = None) -> None:
        """Show the task a recording belongs to (its id starts with the task's name), hide the others."""
        if visible is not None:
            self.task_visible = visible
        if recording_id is not None or visible is None:
            self.task_shown = next((t for t in self.tasks if (recording_id or "").startswith(t)), None)
        for task, nodes in self.tasks.items():
            shown = self.task_visible and task == self.task_shown
            for node in nodes:
                if node.visible != shown:
                    node.visible = shown

    def update(self, q: np.ndarray) -> None:
        """Move the link frames to configuration q, Shape (7,) [rad], unless it is within
        ``DRAWN_JOINT_STEP_RAD`` of the configuration drawn last (an idle arm costs the browser nothing)."""
        q = np.array(q, float)
        if self.drawn_q is not None and np.max(np.abs(q - self.drawn_q)) < DRAWN_JOINT_STEP_RAD:
            return
        self.drawn_q = q
        for link, (position, rotation) in self.model.link_poses(q).items():
            frame = self.links[link]
            frame.position = position
            frame.wxyz = wxyz_from_matrix(rotation)

    def set_visible(self, visible: bool) -> None:
        for frame in self.links.values():
            frame.visible = visible

    def offer_rotation(self, rotate: bool) -> None:
        """Orientation taught: the gizmo offers rotation rings; locked: translation only, larger handles."""
        self.hand.disable_rotations = not rotate
        self.hand.scale = HAND_SCALE_FREE if rotate else HAND_SCALE_LOCKED

    def put_hand(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Put the gizmo at a pose: position Shape (3,) [m], rotation Shape (3, 3)."""
        self.hand.position = position
        self.hand.wxyz = wxyz_from_matrix(rotation)
