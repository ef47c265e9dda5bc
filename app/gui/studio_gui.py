"""The viser studio: the Panda, the virtual hand, the demonstration, the tube and the splines.

Callbacks (viser runs them in a thread pool) only record intents in a lock-guarded
:class:`_Intents`; one fixed-rate loop owns the simulation, steps it at 1 kHz in batches, and pushes
every scene update inside ``server.atomic()``. Optimizations run in a worker thread, debounced, so
moving a slider never stalls the simulation. The scene and the panels are shared by every browser
tab (``server.scene`` / ``server.gui``): all tabs see and drive the same studio.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from app.errors import TeachingError
from app.fixture import ArcLengthPath, LqtConfig, make_phase_law
from app.fixture.simulate import Admittance
from app.gui.scene import box_glyphs, colormap, cylinder_glyphs, rpy_to_wxyz, tube_mesh, wxyz_from_matrix
from app.io import parse_semg_csv
from app.robot import PandaModel, Recorder, SimulatedHuman, TeachingSimulation, solve_ik
from app.robot.execution import execute_tool_trajectory
from app.semg import stiffness_from_semg
from app.splines import ConstraintType, Demonstration, OptimizationConfig, OptimizationResult
from app.studio import Studio
from app.synthetic import OBSTACLE_COURSE, TILTED_WELDING_POINTS

__all__ = ["StudioGui"]

TICK_S = 0.02  # 50 Hz scene updates; physics runs 20 steps a tick
DEBOUNCE_S = 0.08
ZONE_COLOURS = {"red": (220, 40, 40), "yellow": (240, 190, 0), "free": (150, 150, 150)}


@dataclass
class _Intents:
    """What the user asked for, written by callbacks, read by the loop."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    target_position: np.ndarray | None = None
    target_wxyz: np.ndarray | None = None
    stiffness: float = 0.0
    source: str = "slider"
    simulated_human: bool = False
    recording: bool = False
    mode: str = "teach"  # teach | execute | guide
    optimize_at: float | None = None  # when the parameters last changed
    replay_playing: bool = False
    replay_seek: float | None = None
    execute_request: str | None = None
    select_request: str | None = None
    save_request: str | None = None
    discard_request: bool = False
    guide_method: str = "lqt"
    teach_orientation: bool = False


class StudioGui:
    """The 3D studio bound to a viser server.

    Args:
        server: the viser server.
        studio: the shared studio state.
        model: the Panda.
        initial: a recording id to show first.
    """

    def __init__(self, server, studio: Studio, model: PandaModel | None = None, initial: str | None = None) -> None:
        import viser

        self._viser = viser
        self.server, self.studio = server, studio
        self.model = model or PandaModel()
        self.intents = _Intents()
        self.sim = TeachingSimulation(self.model)
        self.human = SimulatedHuman(seed=0)
        self.recorder = Recorder(100.0)
        self.demo: Demonstration | None = None
        self.demo_id: str | None = None
        self.result: OptimizationResult | None = None
        self.version = 0  # increments each time new splines are drawn
        self.tick_seconds = 0.0  # wall time of the last loop tick
        self.status = "ready"
        self.solve_ms = 0.0
        self._worker: threading.Thread | None = None
        self._pending: tuple | None = None
        self._replay = None  # (t, sigma) of the sEMG being replayed
        self._replay_time = 0.0
        self._execution = None  # (times, q) being played back
        self._execution_index = 0
        self._guide = None
        self._handles: dict = {}  # scene handles by the label of their Show checkbox
        self._q_display = self.sim.q
        self._running = True
        self._build_scene()
        self._build_panels()
        studio.listeners.append(self._on_studio_event)
        if initial is not None:
            self.intents.select_request = initial
        self._thread = threading.Thread(target=self._loop, name="studio-loop", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- scene

    def _build_scene(self) -> None:
        import trimesh

        scene = self.server.scene
        scene.set_up_direction("+z")
        self.server.initial_camera.position = (1.35, -0.95, 0.85)
        self.server.initial_camera.look_at = (0.45, 0.0, 0.25)
        scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, position=(0.4, 0.0, 0.0))
        self._links = {}
        for mesh in self.model.meshes:
            frame = scene.add_frame(f"/robot/{mesh.link}", show_axes=False)
            loaded = trimesh.load(mesh.path, force="mesh")
            loaded.visual.face_colors = (235, 235, 240, 255) if "link" in mesh.link else (60, 60, 70, 255)
            scene.add_mesh_trimesh(
                f"/robot/{mesh.link}/mesh", loaded, position=mesh.position, wxyz=rpy_to_wxyz(mesh.rpy)
            )
            self._links[mesh.link] = frame
        self._update_robot(self.sim.q)
        # The task scene: the obstacle course's waypoints and accuracy zones (paper 000 Fig. 9).
        points = np.array([p for p, _ in OBSTACLE_COURSE])
        for k, (point, zone) in enumerate(OBSTACLE_COURSE):
            scene.add_icosphere(f"/task/waypoint_{k}", radius=0.008, color=ZONE_COLOURS[zone], position=point)
        segments = np.stack([points[:-1], points[1:]], axis=1)
        colours = np.array([ZONE_COLOURS[z] for _, z in OBSTACLE_COURSE[1:]], np.uint8)[:, None, :].repeat(2, axis=1)
        scene.add_line_segments("/task/course", segments, colours, thickness=0.002)
        # The tilted welding points of Fig. 14 (the tool tilts +-0.5 rad about x to reach them).
        for name, tilt in (("left", 0.5), ("right", -0.5)):
            point = TILTED_WELDING_POINTS[name]
            scene.add_frame(
                f"/task/welding_{name}",
                axes_length=0.04,
                axes_radius=0.002,
                position=point,
                wxyz=rpy_to_wxyz(np.array([np.pi + tilt, 0.0, 0.0])),
            )
        p, R = self.sim.tool_pose()
        self.gizmo = scene.add_transform_controls("/hand", scale=0.12, position=p, wxyz=wxyz_from_matrix(R))

        @self.gizmo.on_update
        def _(_event) -> None:
            with self.intents.lock:
                self.intents.target_position = np.array(self.gizmo.position)
                self.intents.target_wxyz = np.array(self.gizmo.wxyz)

        self._reference = scene.add_icosphere("/guide/reference", radius=0.01, color=(20, 200, 120), visible=False)

    def _update_robot(self, q: np.ndarray) -> None:
        for link, (position, rotation) in self.model.link_poses(q).items():
            frame = self._links[link]
            frame.position = position
            frame.wxyz = wxyz_from_matrix(rotation)

    # ---------------------------------------------------------------- panels

    def _build_panels(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Recording"):
            self.recording_dropdown = gui.add_dropdown("Demonstration", self._recording_options())
            self.status_text = gui.add_markdown("ready")

            @self.recording_dropdown.on_update
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.select_request = self.recording_dropdown.value

        with gui.add_folder("Stiffness", expand_by_default=False):
            self.source = gui.add_dropdown("Source", ["slider", "sEMG replay"], initial_value="slider")
            self.stiffness_slider = gui.add_slider("Stiffness", 0.0, 1.0, 0.01, 0.0)
            semg_options = [r for r in self.studio.store.ids() if self.studio.store.semg_text(r) is not None]
            self.semg_file = gui.add_dropdown("sEMG file", semg_options or ["(none)"])
            self.play = gui.add_button("Play / pause")
            self.seek = gui.add_slider("Seek [s]", 0.0, 60.0, 0.1, 0.0)
            self.gauge = gui.add_progress_bar(0.0, color="red")
            gui.add_markdown("The bar is the stiffness you apply (the paper's vibrotactile feedback).")

            @self.source.on_update
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.source = self.source.value

            @self.stiffness_slider.on_update
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.stiffness = float(self.stiffness_slider.value)

            @self.semg_file.on_update
            def _(_event) -> None:
                self._load_replay(self.semg_file.value)

            @self.play.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.replay_playing = not self.intents.replay_playing

            @self.seek.on_update
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.replay_seek = float(self.seek.value)

        with gui.add_folder("Teach", expand_by_default=False):
            self.human_box = gui.add_checkbox("Simulated human (tremor, jerks)", False)
            self.orientation_box = gui.add_checkbox("Teach orientation (else locked)", False)

            @self.orientation_box.on_update
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.teach_orientation = bool(self.orientation_box.value)

            record, stop = gui.add_button("Record", color="red"), gui.add_button("Stop")
            self.save_name = gui.add_text("Name", "my demonstration")
            save, discard = gui.add_button("Save"), gui.add_button("Discard")

            @self.human_box.on_update
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.simulated_human = bool(self.human_box.value)

            @record.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.recording, self.intents.mode = True, "teach"

            @stop.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.recording = False

            @save.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.save_request = self.save_name.value

            @discard.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.discard_request = True

        with gui.add_folder("Optimize"):
            self.rho_min = gui.add_slider("rho_min [mm]", 0.5, 20.0, 0.1, 5.0)
            self.rho_max = gui.add_slider("rho_max [mm]", 1.0, 60.0, 0.5, 25.0)
            self.rho_min_rot = gui.add_slider("rho_min rot [deg]", 0.05, 5.0, 0.05, 0.1)
            self.rho_max_rot = gui.add_slider("rho_max rot [deg]", 0.1, 10.0, 0.1, 1.0)
            self.log_lambda = gui.add_slider("log10 lambda", -9.0, -1.0, 0.1, -5.0)
            self.constraint = gui.add_dropdown(
                "Constraint", [c.value for c in ConstraintType], initial_value="cylinder"
            )
            self.progress = gui.add_progress_bar(0.0, animated=True, visible=False)
            self.solve_text = gui.add_markdown("")
            for handle in (
                self.rho_min,
                self.rho_max,
                self.rho_min_rot,
                self.rho_max_rot,
                self.log_lambda,
                self.constraint,
            ):
                handle.on_update(lambda _event: self._request_optimization())

        with gui.add_folder("Show", expand_by_default=False):
            self.show = {
                name: gui.add_checkbox(name, True)
                for name in (
                    "robot",
                    "demonstration",
                    "tube",
                    "approximating (lambda = 0)",
                    "smoothing (unconstrained)",
                    "constrained",
                )
            }
            for name, box in self.show.items():
                box.on_update(lambda _event, name=name: self._apply_visibility())

        self._plots_folder = gui.add_folder("Plots", expand_by_default=False)
        with self._plots_folder:
            self.plot_sigma = None
            self.plot_speed = None
            self.plot_acceleration = None
            self.plot_deviation = None

        with gui.add_folder("Execute", expand_by_default=False):
            run_raw, run_opt = gui.add_button("Run demonstration"), gui.add_button("Run optimized")
            self.execute_text = gui.add_markdown("")

            @run_raw.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.execute_request = "raw"

            @run_opt.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.execute_request = "optimized"

        with gui.add_folder("Guide", expand_by_default=False):
            self.guide_method = gui.add_dropdown("Phase law", ["lqt", "gn", "vm"], initial_value="lqt")
            start, stop_guide = gui.add_button("Start guidance"), gui.add_button("Back to teaching")
            self.guide_text = gui.add_markdown("Drag the hand: the reference follows the optimized path.")
            self._guide_folder = gui.add_folder("Phase", expand_by_default=True)
            self.plot_phase = None

            @start.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.mode, self.intents.guide_method = "guide", self.guide_method.value

            @stop_guide.on_click
            def _(_event) -> None:
                with self.intents.lock:
                    self.intents.mode = "teach"

        with gui.add_folder("Export", expand_by_default=False):
            csv_button, report_button = (
                gui.add_button("Download trajectory CSV"),
                gui.add_button("Download report JSON"),
            )

            @csv_button.on_click
            def _(event) -> None:
                self._download(event.client, "csv")

            @report_button.on_click
            def _(event) -> None:
                self._download(event.client, "json")

    def _recording_options(self) -> list[str]:
        return self.studio.store.ids() or ["(none)"]

    def _config(self) -> OptimizationConfig:
        return OptimizationConfig(
            rho_min=self.rho_min.value / 1000,
            rho_max=max(self.rho_max.value, self.rho_min.value) / 1000,
            rho_min_rot=np.deg2rad(self.rho_min_rot.value),
            rho_max_rot=np.deg2rad(max(self.rho_max_rot.value, self.rho_min_rot.value)),
            lam=10.0**self.log_lambda.value,
            constraint=self.constraint.value,
            time_budget_s=20.0,
        )

    def _request_optimization(self) -> None:
        try:
            config = self._config()
        except TeachingError as error:
            self._set_status(str(error))
            return
        if self.result is not None and self.result.config == config:
            return  # the panel shows what is drawn (e.g. after an optimization run through the API)
        with self.intents.lock:
            self.intents.optimize_at = time.perf_counter()

    def _on_studio_event(self, event: str, recording_id: str | None) -> None:
        if event in ("recording", "deleted"):
            self.recording_dropdown.options = self._recording_options()
        if event == "recording" and recording_id is not None and recording_id != self.demo_id:
            with self.intents.lock:
                self.intents.select_request = recording_id  # an upload appears in the scene
        if event == "optimized" and recording_id == self.demo_id and self._worker is None:
            result = self.studio.latest(recording_id)
            self._pending = (result, 0.0)

    def _load_replay(self, recording_id: str) -> None:
        try:
            text = self.studio.store.semg_text(recording_id)
            if text is None or self.studio.calibration is None:
                self._set_status("sEMG replay needs an sEMG file and a calibration")
                return
            recording = parse_semg_csv(text)
            sigma = stiffness_from_semg(recording.signal, recording.rate_hz, self.studio.calibration)
            self._replay = (recording.t, sigma)
            self.seek.max = float(recording.t[-1])
        except TeachingError as error:
            self._set_status(f"sEMG replay: {error}")

    def _set_status(self, text: str) -> None:
        self.status = text
        self.status_text.content = text

    # ---------------------------------------------------------------- loop

    def stop(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)

    def _loop(self) -> None:
        next_tick = time.perf_counter()
        while self._running:
            started = time.perf_counter()
            try:
                self._tick()
                self.tick_seconds = time.perf_counter() - started
            except Exception as error:  # the loop must survive anything a user does
                self._set_status(f"error: {error}")
            next_tick += TICK_S
            delay = next_tick - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_tick = time.perf_counter()

    def _tick(self) -> None:
        with self.intents.lock:
            intents = {f.name: getattr(self.intents, f.name) for f in fields(self.intents) if f.name != "lock"}
            self.intents.replay_seek = self.intents.execute_request = None
            self.intents.select_request = self.intents.save_request = None
            self.intents.discard_request = False
        if intents["select_request"] and intents["select_request"] != "(none)":
            self._select(intents["select_request"])
        if intents["save_request"] is not None:
            self._save(intents["save_request"])
        if intents["discard_request"]:
            self.recorder.clear()
            self._set_status("recording discarded")
        if intents["replay_seek"] is not None:
            self._replay_time = intents["replay_seek"]
        stiffness = self._stiffness(intents)
        if intents["execute_request"]:
            self._start_execution(intents["execute_request"])
        mode = intents["mode"]
        if self._execution is not None:
            self._play_execution()
        elif mode == "guide":
            self._guide_step(intents)
        else:
            self._guide = None
            self._teach_step(intents, stiffness)
        if intents["optimize_at"] is not None and time.perf_counter() - intents["optimize_at"] > DEBOUNCE_S:
            if self._worker is None and self.demo is not None:
                with self.intents.lock:
                    self.intents.optimize_at = None
                if self.result is None or self.result.config != self._config():
                    self._start_optimization()
        with self.server.atomic():
            self._update_robot(self._q_display)
            self.gauge.value = 100.0 * stiffness
            if self._pending is not None:
                result, seconds = self._pending
                self._pending = None
                self._draw_result(result, seconds)

    def _stiffness(self, intents: dict) -> float:
        if intents["source"] == "sEMG replay" and self._replay is not None:
            t, sigma = self._replay
            if intents["replay_playing"]:
                self._replay_time = (self._replay_time + TICK_S) % float(t[-1])
            return float(np.interp(self._replay_time, t, sigma))
        return float(intents["stiffness"])

    def _teach_step(self, intents: dict, stiffness: float) -> None:
        sim = self.sim
        if sim.config.lock_orientation == intents["teach_orientation"]:
            # Orientation locked (first experiment) or taught (second): the PD follows the choice.
            sim.config = replace(sim.config, lock_orientation=not intents["teach_orientation"])
            sim.locked_rotation = sim.tool_pose()[1]
        if intents["target_position"] is not None:
            sim.hand.position = intents["target_position"]
            from scipy.spatial.transform import Rotation

            w, x, y, z = intents["target_wxyz"]
            sim.hand.rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
        base = np.array(sim.hand.position)
        for _ in range(int(round(TICK_S / self.model.timestep))):
            if intents["simulated_human"]:
                sim.hand.position = base + self.human.offset(sim.time, stiffness)
            sim.step()
            if intents["recording"] and self.recorder.due(sim.time):
                p, R = sim.tool_pose()
                self.recorder.add(sim.time, p, R, stiffness)
        sim.hand.position = base
        self._q_display = sim.q
        if intents["recording"]:
            self.status_text.content = f"recording: {len(self.recorder.t)} samples"

    def _save(self, name: str) -> None:
        if len(self.recorder.t) < 4:
            self._set_status("nothing to save: record at least 4 samples")
            return
        t0 = self.recorder.t[0]
        demo = self.recorder.demonstration(with_orientation=not self.sim.config.lock_orientation)
        demo = Demonstration(demo.t - t0, demo.position, demo.quaternion, stiffness=demo.stiffness)
        try:
            entry = self.studio.save_demonstration(demo, name or "demonstration")
        except TeachingError as error:
            self._set_status(f"not saved: {error}")
            return
        self.recorder.clear()
        self._set_status(f"saved {entry.name} ({entry.n_samples} samples)")
        self._select(entry.id)

    def _select(self, recording_id: str) -> None:
        try:
            self.demo = self.studio.demonstration(recording_id)
        except TeachingError as error:
            self._set_status(f"{recording_id}: {error}")
            return
        self.demo_id = recording_id
        self.recording_dropdown.value = recording_id
        self._draw_demonstration()
        self._start_optimization()

    def _start_optimization(self) -> None:
        demo_id, config = self.demo_id, self._config()
        self.progress.visible = True

        def work() -> None:
            start = time.perf_counter()
            try:
                result = self.studio.optimize(demo_id, config).result
                self._pending = (result, time.perf_counter() - start)
            except TeachingError as error:
                self._set_status(f"optimization: {error}")
            finally:
                self._worker = None
                self.progress.visible = False

        self._worker = threading.Thread(target=work, name="optimize", daemon=True)
        self._worker.start()

    # ---------------------------------------------------------------- drawing

    def _draw_demonstration(self) -> None:
        demo, scene = self.demo, self.server.scene
        sigma = (
            demo.sigma(OptimizationConfig())
            if demo.stiffness is not None or demo.tolerance is not None
            else np.zeros(demo.n_samples)
        )
        self._handles["demonstration"] = scene.add_point_cloud(
            "/demo/points",
            demo.position.astype(np.float32),
            colormap(sigma, 0, 1),
            point_size=0.004,
            point_shape="circle",
        )

    def _draw_result(self, result: OptimizationResult, seconds: float) -> None:
        scene, demo = self.server.scene, result.demonstration
        pos = result.position
        rho = pos.tolerance
        for name in ("/tube/mesh", "/tube/glyphs"):
            try:
                scene.remove_by_name(name)
            except Exception:
                pass
        if pos.constraint is ConstraintType.BALL:
            mesh = tube_mesh(demo.position, rho)
            if mesh is not None:
                self._handles["tube"] = scene.add_mesh_trimesh("/tube/mesh", mesh)
        elif pos.constraint is ConstraintType.BOX:
            import trimesh

            box = trimesh.creation.box((1.0, 1.0, 1.0))
            positions, scales, colours = box_glyphs(demo.position, rho)
            self._handles["tube"] = scene.add_batched_meshes_simple(
                "/tube/glyphs",
                box.vertices,
                box.faces,
                np.tile([1.0, 0, 0, 0], (len(positions), 1)),
                positions,
                batched_scales=scales,
                batched_colors=colours,
                opacity=0.25,
                wireframe=True,
            )
        else:
            import trimesh

            cylinder = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=16)
            positions, wxyz, radii, colours = cylinder_glyphs(demo.position, rho)
            self._handles["tube"] = scene.add_batched_meshes_simple(
                "/tube/glyphs",
                cylinder.vertices,
                cylinder.faces,
                wxyz,
                positions,
                batched_scales=np.repeat(radii[:, None], 3, axis=1),
                batched_colors=colours,
                opacity=0.25,
            )
        u = np.linspace(0, 1, 2000)
        for label, spline, colour in (
            ("approximating (lambda = 0)", pos.approximating, (255, 140, 0)),
            ("smoothing (unconstrained)", pos.smoothing, (120, 120, 120)),
            ("constrained", pos.spline, (20, 160, 60)),
        ):
            points = spline.evaluate(u)
            segments = np.stack([points[:-1], points[1:]], axis=1)
            self._handles[label] = scene.add_line_segments(
                f"/splines/{label.split()[0]}", segments, colour, thickness=0.0025
            )
        self.result = result
        self._show_config(result.config)
        self.version += 1
        self.solve_ms = 1e3 * (pos.search_seconds + pos.solve_seconds)
        self.solve_text.content = (
            f"N + 1 = {pos.spline.n_control_points}, max deviation/rho = {pos.max_violation_ratio:.6f}, "
            f"search {pos.search_seconds * 1e3:.0f} ms + solve {pos.solve_seconds * 1e3:.0f} ms"
        )
        self._set_status(f"{self.demo_id}: optimized (version {self.version})")
        self._draw_plots(result)
        self._apply_visibility()

    def _show_config(self, config: OptimizationConfig) -> None:
        """Put the panel's controls at the parameters of the spline on screen."""
        self.rho_min.value = round(config.rho_min * 1000, 3)
        self.rho_max.value = round(config.rho_max * 1000, 3)
        self.rho_min_rot.value = round(float(np.rad2deg(config.rho_min_rot)), 3)
        self.rho_max_rot.value = round(float(np.rad2deg(config.rho_max_rot)), 3)
        self.log_lambda.value = round(float(np.log10(config.lam)), 3) if config.lam > 0 else -9.0
        self.constraint.value = config.constraint.value

    def _draw_plots(self, result: OptimizationResult) -> None:
        import viser.uplot as uplot

        demo = result.demonstration
        step = max(1, demo.n_samples // 1500)
        t = demo.t[::step]
        sigma = demo.sigma(result.config)[::step]
        rho_mm = result.position.tolerance[::step] * 1000
        columns = result.sample(t)
        speed = np.hypot(np.hypot(columns["vx"], columns["vy"]), columns["vz"])
        accel = np.hypot(np.hypot(columns["ax"], columns["ay"]), columns["az"])
        raw_velocity = np.gradient(demo.position, demo.t, axis=0)
        raw_speed = np.linalg.norm(raw_velocity, axis=1)[::step]
        raw_accel = np.linalg.norm(np.gradient(raw_velocity, demo.t, axis=0), axis=1)[::step]
        ratio = result.position.ratios[::step]
        gui = self.server.gui
        for attr in ("plot_sigma", "plot_speed", "plot_acceleration", "plot_deviation"):
            handle = getattr(self, attr)
            if handle is not None:
                handle.remove()
        with self._plots_folder:
            self._add_plots(gui, uplot, t, sigma, rho_mm, (raw_speed, speed), (raw_accel, accel), ratio)

    def _add_plots(self, gui, uplot, t, sigma, rho_mm, speeds, accelerations, ratio) -> None:
        def plot(title: str, *curves: tuple[str, str, np.ndarray]):
            series = (
                uplot.Series(label="t [s]"),
                *(uplot.Series(label=label, stroke=colour) for label, colour, _ in curves),
            )
            return gui.add_uplot((t, *(values for _, _, values in curves)), series, title=title, aspect=2.0)

        self.plot_sigma = plot(
            "Stiffness and tolerance",
            ("sigma", "red", sigma),
            ("rho / rho_max", "blue", rho_mm / max(rho_mm.max(), 1e-9)),
        )
        self.plot_speed = plot(
            "Speed", ("demonstration [m/s]", "gray", speeds[0]), ("optimized [m/s]", "green", speeds[1])
        )
        self.plot_acceleration = plot(
            "Acceleration",
            ("demonstration [m/s^2]", "gray", accelerations[0]),
            ("optimized [m/s^2]", "green", accelerations[1]),
        )
        self.plot_deviation = plot("Deviation against tolerance", ("deviation / rho", "purple", ratio))

    def _apply_visibility(self) -> None:
        for label, box in self.show.items():
            handles = list(self._links.values()) if label == "robot" else [self._handles.get(label)]
            for handle in handles:
                if handle is not None:
                    handle.visible = bool(box.value)

    # ---------------------------------------------------------------- execution and guidance

    def _start_execution(self, which: str) -> None:
        if self.result is None:
            self._set_status("optimize a demonstration first")
            return
        demo = self.result.demonstration
        columns = self.result.sample()
        if which == "raw":
            positions, quat = demo.position, demo.quaternion
        else:
            positions = np.c_[columns["x"], columns["y"], columns["z"]]
            quat = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
        try:
            log, _ = execute_tool_trajectory(self.model, demo.t, positions, quat)
        except TeachingError as error:
            self._set_status(f"execution: {error}")
            return
        figures = log.pav()
        errors = ", ".join(f"{v * 1e3:.2f}" for v in figures["pav_tracking_error"])
        torques = ", ".join(f"{v:.1f}" for v in figures["pav_torque"])
        self.execute_text.content = f"**{which}**: PAV error [mrad] {errors}; PAV torque [N m] {torques}"
        stride = int(round(TICK_S / self.model.timestep))
        self._execution = log.q[::stride]
        self._execution_index = 0

    def _play_execution(self) -> None:
        self._q_display = self._execution[self._execution_index]
        self._execution_index += 1
        if self._execution_index >= len(self._execution):
            self._execution = None
            self.sim.reset(self._q_display)

    def _guide_step(self, intents: dict) -> None:
        if self.result is None:
            return
        if self._guide is None:
            path = ArcLengthPath.from_spline(self.result.position.spline)
            law = make_phase_law(intents["guide_method"], path, 0.001, LqtConfig(c2=2.0))
            p, _ = self.sim.tool_pose()
            s0 = path.closest_phase(p)
            law.reset(s0)
            self._guide = {"path": path, "law": law, "x": p.copy(), "v": np.zeros(3), "q": self.sim.q}
            centers = path.osculating_center(np.linspace(0, path.length, 400))
            near = np.linalg.norm(centers - path.position(np.linspace(0, path.length, 400)), axis=1) < 0.25
            if near.any():
                self.server.scene.add_point_cloud(
                    "/guide/eds", centers[near].astype(np.float32), (200, 0, 200), point_size=0.004
                )
            self._reference.visible = True
        guide = self._guide
        hand = intents["target_position"] if intents["target_position"] is not None else guide["x"]
        admittance = Admittance()
        for _ in range(int(round(TICK_S / 0.001))):
            force = 400.0 * (hand - guide["x"]) - 20.0 * guide["v"]
            state = guide["law"].step(guide["x"], guide["v"])
            mu = guide["path"].position(state.s)
            accel = (
                force - admittance.damping * guide["v"] - admittance.stiffness * (guide["x"] - mu)
            ) / admittance.mass
            guide["v"] = guide["v"] + 0.001 * accel
            guide["x"] = guide["x"] + 0.001 * guide["v"]
        guide["q"], _ = solve_ik(self.model, guide["x"], None, guide["q"], tolerance=1e-5, max_iterations=10)
        self._q_display = guide["q"]
        self._reference.position = guide["path"].position(state.s)
        history = guide.setdefault("history", [])
        history.append((time.perf_counter(), state.s, state.s_dot))
        del history[:-250]  # the last 5 s
        if len(history) % 10 == 0:
            self._draw_phase(np.array(history))
        self.guide_text.content = (
            f"phase s = {state.s:.3f} m of {guide['path'].length:.3f} m, s_dot = {state.s_dot:.3f} m/s"
        )

    def _draw_phase(self, history: np.ndarray) -> None:
        import viser.uplot as uplot

        if self.plot_phase is not None:
            self.plot_phase.remove()
        t = history[:, 0] - history[-1, 0]
        with self._guide_folder:
            self.plot_phase = self.server.gui.add_uplot(
                (t, history[:, 1], history[:, 2]),
                (
                    uplot.Series(label="t [s]"),
                    uplot.Series(label="s [m]", stroke="green"),
                    uplot.Series(label="s_dot [m/s]", stroke="orange"),
                ),
                title="Phase",
                aspect=2.0,
            )

    def _download(self, client, kind: str) -> None:
        if self.demo_id is None or self.result is None:
            self._set_status("nothing to download yet")
            return
        try:
            if kind == "csv":
                client.send_file_download(
                    f"{self.demo_id}_trajectory.csv", self.studio.trajectory_csv(self.demo_id).encode()
                )
            else:
                import json

                client.send_file_download(
                    f"{self.demo_id}_report.json", json.dumps(self.result.report(), indent=2).encode()
                )
        except TeachingError as error:
            self._set_status(f"download: {error}")

    def snapshot(self) -> dict:
        """What the scene shows now (for the API and the browser test)."""
        pos = self.result.position if self.result is not None else None
        return {
            "recording": self.demo_id,
            "version": self.version,
            "status": self.status,
            "n_control_points": pos.spline.n_control_points if pos else None,
            "rho_min": float(self.rho_min.value) / 1000,
            "max_violation_ratio": pos.max_violation_ratio if pos else None,
            "solve_ms": self.solve_ms,
            "tick_ms": 1e3 * self.tick_seconds,
        }
