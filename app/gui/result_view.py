"""The demonstration, its tolerance tube, the three splines and the overlays in the 3D scene.

A new optimization of the same demonstration redraws only what it changed: a rho change resends
the tube and the splines whose control points moved, never the demonstration. The tube of a long
take is decimated for drawing (at most ``TUBE_GLYPHS`` glyphs or ``TUBE_RINGS`` rings, the narrowest
kept; at most ``DEMO_POINTS`` points of the demonstration, its stiffest and most relaxed kept).
"""

from __future__ import annotations

import numpy as np

from app.gui.scene import (
    COLOURS,
    box_glyphs,
    colormap,
    cylinder_glyphs,
    cylinder_orientations,
    decimate,
    tube_mesh,
)
from app.splines import ConstraintType, Demonstration, OptimizationConfig, OptimizationResult, never_moves

__all__ = ["SPLINES", "TUBE_GLYPHS", "ResultView", "frame_points", "legend_html"]

_NOT_PLACED = {"collision"}  # drawn in the robot's frame already
TUBE_GLYPHS = 600  # at most this many cylinders or boxes: the narrowest and widest of 300 stretches
TUBE_RINGS = 900  # the ball's tube: at most this many rings of 14 vertices
DEMO_POINTS = 20_000  # at most this many points of the demonstration
# The optimized spline is the thickest, so it stays visible where the others run along it.
SPLINE_THICKNESS = {"approximating": 0.0015, "smoothing": 0.002, "constrained": 0.0045}

# The three splines of Fig. 3 of paper 000, by what they are.
SPLINES = (
    ("approximating", "approximating (lambda = 0)", "the minimum-N search's fit without smoothing"),
    ("smoothing", "smoothing (unconstrained)", "smoothing spline at the same N, tolerances ignored"),
    ("constrained", "constrained (optimized)", "the result: smooth and inside the tube"),
)


def _swatch(rgb) -> str:
    r, g, b = (int(c) for c in rgb)
    return f'<span style="display:inline-block;width:1.6em;height:0.7em;background:rgb({r},{g},{b})"></span>'


def legend_html() -> str:
    """The legend of every colour in the scene (the panel's Legend folder)."""
    stops = colormap(np.linspace(0, 1, 9), 0, 1)
    gradient = ",".join(f"rgb({r},{g},{b})" for r, g, b in stops)
    bar = f'<div style="height:0.7em;background:linear-gradient(to right,{gradient})"></div>'
    rows = "".join(
        f"<tr><td>{_swatch(COLOURS[key])}</td><td><b>{label}</b>: {meaning}</td></tr>"
        for key, label, meaning in SPLINES
    )
    extra = "".join(
        f"<tr><td>{_swatch(COLOURS[key])}</td><td>{text}</td></tr>"
        for key, text in (
            ("compare", "an earlier optimization, overlaid (History)"),
            ("out_of_reach", "samples out of the Panda's reach"),
            ("collision", "where a downloaded trajectory first collides"),
            ("trail", "the take being recorded"),
            ("eds", "distance singularities of the guide path (Guide)"),
        )
    )
    return (
        '<div style="font-size:0.8em">'
        "<b>Precision</b> (points: your stiffness sigma; tube: its tolerance rho; waypoints: accuracy zones)"
        f"{bar}"
        '<div style="display:flex;justify-content:space-between"><span>relaxed, sigma 0, rho_max</span>'
        "<span>stiff, sigma 1, rho_min</span></div>"
        f'<table style="margin-top:0.4em">{rows}{extra}</table></div>'
    )


class ResultView:
    """Draws a demonstration and an optimization, and removes what it drew.

    Args:
        server: the viser server.
    """

    def __init__(self, server) -> None:
        self.server = server
        self.handles: dict[str, object] = {}  # by the Show panel's names
        self.visible: dict[str, bool] = {}
        self.drawn: dict[str, object] = {}  # what each handle shows (to skip a redraw of the same)
        self.sent = 0  # scene nodes sent (tests and the bench count them)
        self._orientations: tuple[object, np.ndarray] | None = None  # (demo, cylinder orientations)
        self.pose = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))  # the placement: every path node's position, wxyz

    def _put(self, key: str, handle) -> None:
        old = self.handles.pop(key, None)
        if old is not None and old is not handle and old.name != handle.name:  # a same-name node was replaced
            old.remove()
        self.handles[key] = handle
        self.sent += 1
        if not self.visible.get(key, True):
            handle.visible = False
        if key not in _NOT_PLACED:
            handle.position, handle.wxyz = self.pose

    def place(self, placement) -> None:
        """Show every path node where the placement puts it (p -> R_z(yaw) p + t: the node's own pose)."""
        half = 0.5 * np.deg2rad(placement.yaw_deg)
        pose = (tuple(float(v) for v in placement.translation), (float(np.cos(half)), 0.0, 0.0, float(np.sin(half))))
        if pose == self.pose:
            return
        self.pose = pose
        for key, handle in self.handles.items():
            if key not in _NOT_PLACED:
                handle.position, handle.wxyz = pose

    def drop(self, *keys: str) -> None:
        """Remove what was drawn under these names."""
        for key in keys:
            self.drawn.pop(key, None)
            handle = self.handles.pop(key, None)
            if handle is not None:
                handle.remove()

    def mark_collision(self, position) -> None:
        """A red sphere where the exported trajectory first collides, in the robot's frame (None: none)."""
        if position is None:
            self.drop("collision")
            return
        point = np.asarray(position, dtype=float)
        sphere = self.server.scene.add_icosphere("/collision", radius=0.012, color=COLOURS["collision"])
        sphere.position = tuple(float(v) for v in point)
        self._put("collision", sphere)

    def set_visible(self, key: str, visible: bool) -> None:
        self.visible[key] = visible
        if key in self.handles:
            self.handles[key].visible = visible

    def draw_demonstration(self, demo: Demonstration, first_unreachable: int | None = None) -> int:
        """The samples coloured by stiffness; from the first one out of the Panda's reach (by the IK at the
        placement, app.robot.reach) on, highlighted. Returns how many are highlighted."""
        has_channel = demo.stiffness is not None or demo.tolerance is not None
        sigma = demo.sigma(OptimizationConfig()) if has_channel else np.zeros(demo.n_samples)
        scene = self.server.scene
        shown = decimate(demo.n_samples, DEMO_POINTS, sigma)  # a long take: the stiffest and most relaxed kept
        self._put(
            "demonstration",
            scene.add_point_cloud(
                "/demo/points",
                demo.position[shown].astype(np.float32),
                colormap(sigma[shown], 0, 1),
                point_size=0.004,
                point_shape="circle",
            ),
        )
        far = np.zeros(demo.n_samples, dtype=bool)
        if first_unreachable is not None:
            far[first_unreachable:] = True
        if far.any():
            outside = demo.position[far]
            outside = outside[decimate(len(outside), TUBE_GLYPHS)]
            self._put(
                "out of reach",
                scene.add_point_cloud(
                    "/demo/out_of_reach",
                    outside.astype(np.float32),
                    COLOURS["out_of_reach"],
                    point_size=0.009,
                    point_shape="diamond",
                ),
            )
        else:
            self.drop("out of reach")
        return int(far.sum())

    def draw_result(self, result: OptimizationResult) -> None:
        """The tolerance tube (or glyphs) and the three splines of one optimization; unchanged parts are not resent."""
        demo, pos = result.demonstration, result.position
        tube_key = (id(demo), pos.constraint, result.config.rho_min, result.config.rho_max)
        old = self.drawn.get("tube")
        if old is None or old[0] != tube_key or not np.array_equal(old[1], pos.tolerance):
            self._draw_tube(result)
            self.drawn["tube"] = (tube_key, pos.tolerance)
        splines = {"approximating": pos.approximating, "smoothing": pos.smoothing, "constrained": pos.spline}
        for key, spline in splines.items():
            old = self.drawn.get(key)
            if (
                old is not None
                and old.shape == spline.control_points.shape
                and np.array_equal(old, spline.control_points)
            ):
                continue
            self._put(key, self._curve(f"/splines/{key}", spline, COLOURS[key], SPLINE_THICKNESS[key]))
            self.drawn[key] = spline.control_points

    def _draw_tube(self, result: OptimizationResult) -> None:
        import trimesh

        scene, demo, pos = self.server.scene, result.demonstration, result.position
        rho, limits = pos.tolerance, (result.config.rho_min, result.config.rho_max)
        if pos.constraint is ConstraintType.BALL:
            mesh = tube_mesh(demo.position, rho, *limits, limit=TUBE_RINGS)
            if mesh is not None:
                self._put("tube", scene.add_mesh_trimesh("/tube/mesh", mesh))
            else:
                self.drop("tube")
        elif pos.constraint is ConstraintType.BOX:
            box = trimesh.creation.box((1.0, 1.0, 1.0))
            positions, scales, colours = box_glyphs(demo.position, rho, *limits, limit=TUBE_GLYPHS)
            self._put(
                "tube",
                scene.add_batched_meshes_simple(
                    "/tube/glyphs",
                    box.vertices,
                    box.faces,
                    np.tile([1.0, 0, 0, 0], (len(positions), 1)),
                    positions,
                    batched_scales=scales,
                    batched_colors=colours,
                    opacity=0.25,
                    wireframe=True,
                ),
            )
        elif not never_moves(demo.position):  # a take that never moves has no tangent: no cylinders
            if self._orientations is None or self._orientations[0] is not demo:
                self._orientations = (demo, cylinder_orientations(demo.position))
            cylinder = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=16)
            positions, wxyz, radii, colours = cylinder_glyphs(
                demo.position, rho, *limits, limit=TUBE_GLYPHS, orientations=self._orientations[1]
            )
            self._put(
                "tube",
                scene.add_batched_meshes_simple(
                    "/tube/glyphs",
                    cylinder.vertices,
                    cylinder.faces,
                    wxyz,
                    positions,
                    batched_scales=np.repeat(radii[:, None], 3, axis=1),
                    batched_colors=colours,
                    opacity=0.25,
                ),
            )
        else:
            self.drop("tube")

    def draw_compare(self, result: OptimizationResult | None) -> None:
        """Overlay an earlier optimization's constrained spline (None removes it)."""
        if result is None:
            self.drop("compare")
            return
        self._put("compare", self._curve("/splines/compare", result.position.spline, COLOURS["compare"], 0.004))

    def _curve(self, name: str, spline, colour, thickness: float):
        points = spline.evaluate(np.linspace(0, 1, 2000))
        segments = np.stack([points[:-1], points[1:]], axis=1)
        return self.server.scene.add_line_segments(name, segments, colour, thickness=thickness)

    def draw_trail(self, points: np.ndarray | None) -> None:
        """The take being recorded: points Shape (k, 3) [m] (None or fewer than 2 removes it)."""
        if points is None or len(points) < 2:
            self.drop("trail")
            return
        step = max(1, len(points) // 3000)
        points = np.asarray(points[::step], dtype=float)
        segments = np.stack([points[:-1], points[1:]], axis=1)
        self._put(
            "trail", self.server.scene.add_line_segments("/take/trail", segments, COLOURS["trail"], thickness=0.003)
        )

    def clear(self) -> None:
        """Remove everything this view drew (a deleted recording)."""
        self.drop(*list(self.handles))


def frame_points(server, points: np.ndarray, clients=None) -> None:
    """Point every tab's camera (or these clients') at a path, Shape (n, 3) [m], from the usual side."""
    points = np.asarray(points, dtype=float)
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    radius = max(float(np.linalg.norm(high - low)) * 0.5, 0.1)  # the bounding sphere of the path
    direction = np.array([1.35, -0.95, 0.85]) - np.array([0.45, 0.0, 0.25])
    direction /= np.linalg.norm(direction)
    for client in clients if clients is not None else server.get_clients().values():
        camera = client.camera
        aspect = camera.image_width / camera.image_height if camera.image_height else 1.0
        fov = camera.fov or np.deg2rad(50.0)  # before the tab reported its camera: viser's default
        # The narrower of the vertical and horizontal fields of view must hold the whole sphere.
        half = 0.5 * min(fov, 2 * np.arctan(np.tan(0.5 * fov) * aspect))
        distance = 1.1 * radius / np.sin(max(half, 0.05))
        camera.look_at = centre
        camera.position = centre + distance * direction
