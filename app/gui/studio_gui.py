"""The viser studio: composition of the panels and views, and the one loop that owns the simulation.

Callbacks (viser runs them in a thread pool) only record intents (:mod:`app.gui.state`); one
fixed-rate loop takes them each tick, steps the simulated Panda so that simulated time keeps up
with the wall clock, records takes, drains the outcomes of background work (optimizations,
executions, exports: :mod:`app.gui.worker`) and pushes every scene update inside
``server.atomic()``. The scene and the panels are shared by every browser tab (``server.scene`` /
``server.gui``); only the first-run guide (Help) and downloads go to one tab. Threads: the loop owns the
simulation, the views and the handles; the workers own nothing and hand results back through a
queue; the Studio (recordings, results, calibration) has its own lock.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import fields, replace

import numpy as np
from scipy.spatial.transform import Rotation

from app.errors import TeachingError
from app.gui import panels
from app.gui.guidance import GUIDE_LAWS, GuidanceSession
from app.gui.live_panel import build_live_panel
from app.gui.parameters import config_parameters, panel_config, panel_values
from app.gui.plots import phase_plot, result_plots
from app.gui.recorder import TakeRecorder
from app.gui.result_view import ResultView, frame_points, out_of_reach
from app.gui.robot_view import RobotView
from app.gui.scene import wxyz_from_matrix
from app.gui.state import Intents, Request
from app.gui.worker import Outcome, Worker
from app.robot import PandaModel, SimulatedHuman, TeachingSimulation
from app.selection import result_file_name
from app.splines import OptimizationConfig, OptimizationResult
from app.studio import Studio

__all__ = ["StudioGui"]

logger = logging.getLogger(__name__)

TICK_S = 0.02  # 50 scene updates a second; physics catches up with the wall clock each tick
MAX_CATCH_UP_S = 0.1  # after a stall, simulated time skips ahead at most this much per tick
TRAIL_EVERY = 5  # ticks between redraws of the recording trail
GUI_TIME_BUDGET_S = 20.0
PANEL_WIDTH_PX = 300
LIVE_SOURCE = "live sEMG"


def _same_config(a: OptimizationConfig, b: OptimizationConfig) -> bool:
    """Whether two configs give the same optimization (the time budget a run was given aside)."""
    # Field by field: a replace() would validate the whole config again on every tick of the loop.
    return all(getattr(a, f.name) == getattr(b, f.name) for f in fields(a) if f.compare and f.name != "time_budget_s")


class StudioGui:
    """The 3D studio bound to a viser server.

    Args:
        server: the viser server.
        studio: the shared studio state.
        model: the Panda.
        initial: a recording id to show first.
    """

    def __init__(self, server, studio: Studio, model: PandaModel | None = None, initial: str | None = None) -> None:
        self.server, self.studio = server, studio
        self.model = model or PandaModel()
        self.intents = Intents()
        self.sim = TeachingSimulation(self.model)
        self.human = SimulatedHuman(seed=0)
        self.recorder = TakeRecorder(100.0)
        self.demo_id: str | None = None
        self.demo = None
        self.result: OptimizationResult | None = None
        self.stored = None  # the StoredResult drawn (its result_id names the exports)
        self.wanted: OptimizationConfig = panel_config(
            panel_values(), OptimizationConfig(time_budget_s=GUI_TIME_BUDGET_S)
        )
        self.version = 0  # increments each time new splines are drawn
        self.updates = 0  # ticks whose scene updates were pushed to the clients
        self.tick_seconds = 0.0
        self.status = "ready"
        self.solve_ms = 0.0
        self._history_labels: dict[str, object] = {}  # History menu label -> StoredResult
        self._failed: tuple | None = None  # (recording, config) whose optimization failed: not retried
        self._executions: dict[str, dict] = {}
        self._playback: tuple[np.ndarray, int] | None = None
        self._replay: tuple[str, np.ndarray, np.ndarray] | None = None
        self._replay_failed: str | None = None
        self._replay_time = 0.0
        self._guide: GuidanceSession | None = None
        self._phase_plot = None
        self._plots: list = []
        self._ticks = 0
        self._q_display = self.sim.q
        self._orientation_taught = False
        self._outcomes: queue.Queue[Outcome] = queue.Queue()
        self._optimizer = Worker("studio-optimize", self._outcomes)
        self._jobs = Worker("studio-jobs", self._outcomes)
        self._execution_model: PandaModel | None = None  # the jobs thread's own model (Pinocchio data is not shared)
        self._sources: dict[str, Callable[[], float | None]] = {}  # stiffness sources besides slider and replay
        self._source = "slider"  # the stiffness source of the last tick
        self._build()
        studio.listeners.append(self._on_studio_event)
        studio.selection.listeners.append(self._on_selection)
        if initial is not None:
            self.intents.request("select", initial)
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="studio-loop", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- composition

    def _build(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="medium", show_share_button=False, show_logo=False)
        gui.set_panel_label("Teaching studio")
        gui.main_panel.dock_right()  # beside the scene, never over it
        gui.main_panel.set_width(PANEL_WIDTH_PX)
        self.robot = RobotView(self.server, self.model)
        p, R = self.sim.tool_pose()
        self.robot.build(self.sim.q, p, wxyz_from_matrix(R))
        panels.bind_hand(self.robot.hand, self.intents)
        self.view = ResultView(self.server)
        self.help = panels.help_panel(gui, self.intents)
        self.recording = panels.recording_panel(gui, self.intents, self._recording_ids())
        self.stiffness = panels.stiffness_panel(gui, self.intents, self._semg_ids())
        with gui.add_folder("Live sEMG", expand_by_default=False):
            self.live = build_live_panel(gui, self.studio)
        self.add_stiffness_source(LIVE_SOURCE, self.live.stiffness)
        self.teach = panels.teach_panel(gui, self.intents)
        self.optimize = panels.optimize_panel(gui, self.intents)
        self.history = panels.history_panel(gui, self.intents)
        self.show = panels.show_panel(gui, self._toggle)
        panels.legend_panel(gui)
        self.plots_folder = panels.plots_panel(gui)
        self.execute = panels.execute_panel(gui, self.intents)
        self.guide = panels.guide_panel(gui, self.intents)
        self.export = panels.export_panel(gui, self.intents)

    def add_stiffness_source(self, name: str, read: Callable[[], float | None]) -> None:
        """Offer another stiffness source in the Stiffness panel (call while building, before the loop runs).

        Args:
            name: the name shown in the Source menu.
            read: called by the loop each tick; sigma in [0, 1], or None when it has no data (the slider's
                value is used then).
        """
        self._sources[name] = read
        self.stiffness.source.options = [*panels.STIFFNESS_SOURCES, *self._sources]

    def _toggle(self, name: str, visible: bool) -> None:
        self.intents.request("toggle", (name, visible))

    def _on_studio_event(self, event: str, recording_id: str | None) -> None:
        """Called by the Studio from any thread: recorded as a request for the loop."""
        self.intents.request("studio", (event, recording_id))

    def _on_selection(self, selection) -> None:
        """The page changed the shared selection (any thread): the loop follows it."""
        if selection.source != "gui":
            self.intents.request("selection", selection)

    def _recording_ids(self) -> list[str]:
        return self.studio.store.ids()

    def _semg_ids(self) -> list[str]:
        return [entry.id for entry in self.studio.store.list() if entry.has_semg]  # no file read

    # ---------------------------------------------------------------- loop

    def stop(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)
        self._optimizer.stop()
        self._jobs.stop()

    def _loop(self) -> None:
        next_tick = last = time.perf_counter()
        failure = None
        while self._running:
            started = time.perf_counter()
            elapsed, last = min(started - last, MAX_CATCH_UP_S), started
            try:
                self._tick(elapsed)
                failure = None
            except Exception as error:  # a bug: keep its traceback, tell the user, keep the studio running
                if repr(error) != failure:  # once per distinct failure, not 50 times a second
                    logger.exception("studio loop tick failed")
                failure = repr(error)
                self._set_status("internal error in the studio loop; the traceback is in the log")
            self.tick_seconds = time.perf_counter() - started
            next_tick += TICK_S
            delay = next_tick - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_tick = time.perf_counter()

    def _tick(self, elapsed: float) -> None:
        intents, requests = self.intents.take()
        with self.server.atomic():
            for request in requests:
                self._isolated(self._handle, request, intents)
            while True:
                try:
                    outcome = self._outcomes.get_nowait()
                except queue.Empty:
                    break
                self._isolated(self._apply, outcome)
            self._maybe_optimize(intents)
            stiffness = self._stiffness(intents, elapsed)
            self._step(intents, stiffness, elapsed)
            self.robot.update(self._q_display)
            self.stiffness.gauge.value = 100.0 * stiffness
            self._show_take()
            self.live.refresh()
            self.updates += 1
        self._ticks += 1

    # ---------------------------------------------------------------- requests

    def _isolated(self, handle, *args) -> None:
        """Handle one request or outcome; a failure is reported and never drops the others of the tick."""
        try:
            handle(*args)
        except TeachingError as error:
            self._set_status(f"{self.demo_id or 'studio'}: {error}")
        except Exception:  # a bug: keep its traceback, go on with the next request
            logger.exception("studio request %r failed", args[0])
            self._set_status("internal error (the traceback is in the log); the studio goes on")

    def _handle(self, request: Request, intents: dict) -> None:
        kind, value = request.kind, request.value
        if kind == "select":
            self._select(value)
        elif kind == "save":
            self._save(value)
        elif kind == "discard":
            self.recorder.clear()
            self.intents.set(recording=False)
            self.view.draw_trail(None)
            self._set_status("take discarded")
        elif kind == "optimize":
            self.wanted = replace(value, time_budget_s=GUI_TIME_BUDGET_S)
            if self.demo_id is None:
                self._set_status("select a recording first")
            elif self.result is not None and _same_config(self.result.config, self.wanted):
                self._set_status(f"{self.demo_id}: already optimized with these values")
        elif kind == "execute":
            self._start_execution(value)
        elif kind == "download":
            self._start_download(request.client, *value)
        elif kind == "reset_hand":
            self._hand_to_tool()
        elif kind == "frame":
            if self.demo is not None:
                frame_points(self.server, self.demo.position, [request.client] if request.client else None)
        elif kind == "seek":
            self._replay_time = value
        elif kind == "toggle":
            name, visible = value
            if name == "robot":
                self.robot.set_visible(visible)
            else:
                self.view.set_visible(name, visible)
        elif kind == "restore":
            stored = self._history_result(value)
            if stored is not None:
                self._show_result(stored)
                self.wanted = stored.result.config
        elif kind == "compare":
            stored = self._history_result(value) if value else None
            self.view.draw_compare(stored.result if stored is not None else None)
        elif kind == "selection":
            self._follow_selection(value)
        elif kind == "refused":
            self._set_status(f"refused: {value}")
        elif kind == "studio":
            self._studio_event(*value)
        else:
            logger.error("unknown studio request %r", kind)

    def _studio_event(self, event: str, recording_id: str | None) -> None:
        if event in ("recording", "deleted"):
            self._refresh_lists()
        if event == "recording" and recording_id is not None and recording_id != self.demo_id:
            self._select(recording_id)  # a saved or uploaded recording appears in the scene
        elif event == "deleted" and recording_id == self.demo_id:
            self.view.clear()
            self.demo_id, self.demo, self.result, self.stored = None, None, None, None
            self._refresh_history()
            self.studio.selection.update("gui", recording_id=None, result_id=None)
            self._remove_plots()
            self._set_status(f"{recording_id} was deleted")
        elif event == "optimized" and recording_id == self.demo_id:
            try:
                latest = self.studio.result(recording_id)
            except TeachingError as error:  # deleted meanwhile
                logger.info("optimized event for %s: %s", recording_id, error)
                return
            if latest.result is not self.result:
                self._show_result(latest)
            else:
                self._refresh_history()
        elif event == "calibration":
            self._replay, self._replay_failed = None, None  # replay again with the new calibration

    def _refresh_lists(self) -> None:
        self.recording.dropdown.options = self._recording_ids() or [panels.NO_RECORDING]
        self.stiffness.semg_file.options = self._semg_ids() or [panels.NO_RECORDING]

    def _select(self, recording_id: str) -> None:
        if recording_id not in self.recording.dropdown.options:
            self._refresh_lists()
        try:
            demo = self.studio.demonstration(recording_id)
        except TeachingError as error:
            self._set_status(f"{recording_id}: {error}")
            return
        self.demo_id, self.demo, self.result, self.stored = recording_id, demo, None, None
        self.recording.dropdown.value = recording_id
        self.studio.selection.update("gui", recording_id=recording_id)
        far = self.view.draw_demonstration(demo)
        self.view.drop("tube", "approximating", "smoothing", "constrained", "compare")
        self._remove_plots()
        self._executions.clear()
        self.execute.figures.content = ""
        self._refresh_history()
        stiffness = {
            "stiffness": "stiffness column",
            "tolerance": "tolerance column",
            "uniform": "no stiffness column: uniform stiffness = the Stiffness slider",
        }[demo.stiffness_source]
        if self.studio.store.semg_text(recording_id) is not None and self.studio.calibration is not None:
            stiffness = "stiffness from its sEMG"
        reach = f"; **{far} samples out of the Panda's reach** (magenta)" if far else ""
        self.recording.summary.content = (
            f"**{recording_id}**: {demo.n_samples} samples, {demo.duration:.1f} s, {stiffness}{reach}"
        )
        self._set_status(f"{recording_id}: optimizing" + (f" ({far} samples out of reach)" if far else ""))

    def _save(self, name: str) -> None:
        if self.recorder.count < 4:
            self._set_status("nothing to save: record a take of at least 4 samples first")
            return
        self.recorder.stop(self.sim.time)
        self.intents.set(recording=False)
        live = self._source == LIVE_SOURCE and self.live.stiffness() is not None
        demo = self.recorder.demonstration(with_orientation=self._orientation_taught, on_clock=live)
        try:
            if live:  # with the raw sEMG of the take, both on the LSL clock
                entry = self.studio.save_live_take(demo, name or "demonstration")
            else:
                entry = self.studio.save_demonstration(demo, name or "demonstration")
        except TeachingError as error:
            self._set_status(f"take not saved: {error}")
            return
        self.recorder.clear()
        self.view.draw_trail(None)
        self._set_status(f"saved {entry.id} ({entry.n_samples} samples at {self.recorder.rate_hz:g} Hz)")
        if entry.id != self.demo_id:
            self._select(entry.id)

    # ---------------------------------------------------------------- optimization

    def _maybe_optimize(self, intents: dict) -> None:
        if self.demo_id is None or self._optimizer.busy("optimize"):
            return
        if self.result is not None and _same_config(self.result.config, self.wanted):
            return
        if self._failed == (self.demo_id, self.wanted):
            return
        recording_id, config = self.demo_id, self.wanted
        if self.demo.stiffness_source == "uniform":
            config = replace(config, uniform_stiffness=float(intents["stiffness"]))
            if self.result is not None and _same_config(self.result.config, config):
                return
        self.optimize.progress.visible = True
        self._optimizer.submit(
            "optimize", lambda: self.studio.optimize(recording_id, config), tag=(recording_id, config)
        )

    def _apply(self, outcome: Outcome) -> None:
        if outcome.kind == "optimize":  # value: a StoredResult
            self.optimize.progress.visible = self._optimizer.busy("optimize")
            recording_id, config = outcome.tag
            if outcome.error is not None:
                self._failed = (recording_id, config)
                self._set_status(f"{recording_id}: optimization failed: {outcome.error}")
            elif recording_id == self.demo_id and outcome.value.result is not self.result:
                self._failed = None
                self._show_result(outcome.value)
        elif outcome.kind == "execute":
            self._finish_execution(outcome)
        elif outcome.kind == "download":
            client, name = outcome.tag
            if outcome.error is not None:
                self.export.message.content = f"**Not exported:** {outcome.error}"
                self._set_status(f"{self.demo_id}: export refused: {outcome.error}")
            else:
                client.send_file_download(name, outcome.value)
                self.export.message.content = f"Downloaded `{name}`."

    def _show_result(self, stored) -> None:
        """Draw a stored result, put its parameters in the panel, plot it, share it with the page."""
        result = stored.result
        self.view.draw_result(result)
        self.result, self.stored = result, stored
        self.version += 1
        pos = result.position
        self.solve_ms = 1e3 * (pos.search_seconds + pos.solve_seconds)
        values = panel_values(result.config)
        for name, handle in self.optimize.fields.items():
            handle.value = float(values[name])
        self.optimize.constraint.value = str(values["constraint"])
        self.optimize.message.content = ""
        self.optimize.summary.content = (
            f"**{self.demo_id}** ({stored.result_id}): N + 1 = {pos.spline.n_control_points}, worst deviation / rho = "
            f"{pos.max_violation_ratio:.4f}, J2 = {pos.J2:.3g}, {self.solve_ms:.0f} ms"
        )
        self._refresh_history()
        self._remove_plots()
        with self.plots_folder:
            self._plots = result_plots(self.server.gui, result)
        columns = result.sample()
        far = int(out_of_reach(np.c_[columns["x"], columns["y"], columns["z"]]).sum())
        reach = f"; {far} optimized samples out of reach" if far else ""
        self._set_status(f"{self.demo_id}: optimized (version {self.version}){reach}")
        self.studio.selection.update(
            "gui", recording_id=self.demo_id, parameters=config_parameters(result.config), result_id=stored.result_id
        )

    def _follow_selection(self, selection) -> None:
        """The page chose a recording, parameters or a result: the scene shows the same."""
        if selection.recording_id is None or selection.recording_id != self.demo_id:
            if selection.recording_id is not None:
                self._select(selection.recording_id)
            return
        if selection.parameters:
            try:
                self.wanted = replace(
                    OptimizationConfig.from_mapping(config_parameters(self.wanted) | selection.parameters),
                    time_budget_s=GUI_TIME_BUDGET_S,
                )
            except TeachingError as error:
                self._set_status(f"the page's parameters were refused: {error}")
        if selection.result_id is not None and (self.stored is None or self.stored.result_id != selection.result_id):
            try:
                self._show_result(self.studio.result(self.demo_id, selection.result_id))
            except TeachingError as error:
                self._set_status(f"{self.demo_id}: {error}")

    def _remove_plots(self) -> None:
        for plot in self._plots:
            plot.remove()
        self._plots = []

    def _history_label(self, k: int, stored) -> str:
        c, pos = stored.result.config, stored.result.position
        return (
            f"#{k + 1} {stored.result_id}: rho {c.rho_min * 1e3:g}-{c.rho_max * 1e3:g} mm, lambda {c.lam:.0e}, "
            f"{c.constraint.value}, N+1 {pos.spline.n_control_points}, worst {pos.max_violation_ratio:.3f}, "
            f"J2 {pos.J2:.3g}, {stored.seconds * 1e3:.0f} ms"
        )

    def _refresh_history(self) -> None:
        results = []
        if self.demo_id is not None:
            try:
                results = self.studio.history(self.demo_id)
            except TeachingError as error:
                logger.info("history of %s: %s", self.demo_id, error)
        labels = [self._history_label(k, r) for k, r in enumerate(results)][::-1]
        self._history_labels = dict(zip(labels, results[::-1], strict=True))
        self.history.choice.options = labels or ["(none yet)"]
        rows = "\n".join(
            f"| {k + 1} | {r.result.config.rho_min * 1e3:g}-{r.result.config.rho_max * 1e3:g} | "
            f"{r.result.config.lam:.0e} | "
            f"{r.result.config.constraint.value} | {r.result.position.spline.n_control_points} | "
            f"{r.result.position.max_violation_ratio:.3f} | {r.result.position.J2:.3g} | {r.seconds * 1e3:.0f} |"
            f"{' **shown**' if r.result is self.result else ''} |"
            for k, r in enumerate(results)
        )
        header = (
            "| # | rho [mm] | lambda | constraint | N+1 | worst dev/rho | J2 | ms | |\n"
            "|---|---|---|---|---|---|---|---|---|\n"
        )
        self.history.table.content = header + rows if results else ""

    def _history_result(self, label: str | None):
        return self._history_labels.get(label) if label else None

    # ---------------------------------------------------------------- stiffness and the simulation

    def _stiffness(self, intents: dict, elapsed: float) -> float:
        self._source = intents["source"]
        if intents["source"] in self._sources:
            sigma = self._sources[intents["source"]]()
            return float(intents["stiffness"]) if sigma is None else float(np.clip(sigma, 0.0, 1.0))
        if intents["source"] != "sEMG replay":
            return float(intents["stiffness"])
        file = intents["replay_file"]
        if file and (self._replay is None or self._replay[0] != file) and self._replay_failed != file:
            self._load_replay(file)
        if self._replay is None or self._replay[0] != file:
            return float(intents["stiffness"])
        _, t, sigma = self._replay
        if intents["replay_playing"]:
            self._replay_time = (self._replay_time + elapsed) % float(t[-1])
        return float(np.interp(self._replay_time, t, sigma))

    def _load_replay(self, recording_id: str) -> None:
        from app.io import parse_semg_csv
        from app.semg import stiffness_from_semg

        try:
            text = self.studio.store.semg_text(recording_id)
            if text is None:
                raise TeachingError(f"{recording_id} has no sEMG file")
            if self.studio.calibration is None:
                raise TeachingError("upload an MVC calibration first (the page's MVC calibration form)")
            recording = parse_semg_csv(text)
            sigma = stiffness_from_semg(recording.signal, recording.rate_hz, self.studio.calibration)
        except TeachingError as error:
            self._replay_failed = recording_id
            self._set_status(f"sEMG replay of {recording_id}: {error}")
            return
        t = recording.t - recording.t[0]
        self._replay = (recording_id, t, sigma)
        self._replay_time = 0.0
        self.stiffness.seek.max = float(t[-1])
        self._set_status(f"replaying the sEMG of {recording_id} ({t[-1]:.0f} s): press Play")

    def _step(self, intents: dict, stiffness: float, elapsed: float) -> None:
        if not intents["recording"] and self.recorder.active:
            # Before anything moves the simulated clock (guidance resets it): the take ends where it was.
            self.recorder.stop(self.sim.time)
            self._set_status(f"take stopped: {self.recorder.count} samples; name it and Save, or Discard")
            self.view.draw_trail(np.array(self.recorder.position) if self.recorder.count else None)
        if self._playback is not None:
            self._play_execution()
            return
        if intents["mode"] == "guide":
            self._guide_step(intents, elapsed)
            return
        if self._guide is not None:
            self._leave_guidance()
        self._teach_step(intents, stiffness, elapsed)

    def _teach_step(self, intents: dict, stiffness: float, elapsed: float) -> None:
        sim = self.sim
        if intents["teach_orientation"] != self._orientation_taught:
            # Locked (first experiment) or taught (second): the controller and the gizmo follow the choice.
            self._orientation_taught = intents["teach_orientation"]
            sim.config = replace(sim.config, lock_orientation=not self._orientation_taught)
            sim.locked_rotation = sim.tool_pose()[1]
            self.robot.offer_rotation(self._orientation_taught)
        if intents["recording"] and not self.recorder.active:
            self.recorder.start(sim.time)
            self._set_status("recording a take: drag the hand, then Stop")
        if intents["target_position"] is not None:
            sim.hand.position = np.array(intents["target_position"])
        if intents["target_wxyz"] is not None:
            w, x, y, z = intents["target_wxyz"]
            sim.hand.rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
        base = np.array(sim.hand.position)
        for _ in range(int(round(elapsed / self.model.timestep))):
            if intents["simulated_human"]:
                sim.hand.position = base + self.human.offset(sim.time, stiffness)
            sim.step()
            if self.recorder.due(sim.time):
                p, R = sim.tool_pose()
                self.recorder.add(p, R, stiffness)
        sim.hand.position = base
        self._q_display = sim.q

    def _show_take(self) -> None:
        rec = self.recorder
        if rec.active:
            self.teach.take.content = f"**recording** {rec.elapsed:.1f} s, {rec.count} samples ({rec.rate_hz:g} Hz)"
            if self._ticks % TRAIL_EVERY == 0 and rec.count >= 2:
                self.view.draw_trail(np.array(rec.position))
        elif rec.count:
            self.teach.take.content = f"take: {rec.elapsed:.1f} s, {rec.count} samples, not saved"
        else:
            self.teach.take.content = "no take"

    def _hand_to_tool(self) -> None:
        p, R = self.sim.tool_pose()
        self.sim.hand.position, self.sim.hand.rotation = p, R
        self.intents.set(target_position=None, target_wxyz=None)
        self.robot.put_hand(p, R)
        self._set_status("hand put back on the tool")

    # ---------------------------------------------------------------- execution

    def _start_execution(self, which: str) -> None:
        if self.result is None:
            self._set_status("optimize a demonstration first")
            return
        if self._jobs.busy("execute"):
            self._set_status("an execution is already running")
            return
        result, recording_id = self.result, self.demo_id
        self.intents.set(recording=False)

        def run():
            from app.robot.execution import execute_tool_trajectory

            if self._execution_model is None:
                self._execution_model = PandaModel()
            demo = result.demonstration
            if which == "raw":
                positions, quat = demo.position, demo.quaternion
            else:
                columns = result.sample()
                positions = np.c_[columns["x"], columns["y"], columns["z"]]
                quat = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
            log, _ = execute_tool_trajectory(self._execution_model, demo.t, positions, quat)
            return log

        self._set_status(f"{recording_id}: executing the {which} trajectory on the simulated Panda")
        self._jobs.submit("execute", run, tag=(recording_id, which))

    def _finish_execution(self, outcome: Outcome) -> None:
        recording_id, which = outcome.tag
        if outcome.error is not None:
            self._set_status(f"{recording_id}: execution of the {which} trajectory failed: {outcome.error}")
            return
        if recording_id != self.demo_id:
            return
        log = outcome.value
        self._executions[which] = log.pav()
        stride = max(1, int(round(TICK_S / self.model.timestep)))
        self._playback = (log.q[::stride], 0)
        rows = []
        for k in range(7):
            cells = []
            for kind in ("raw", "optimized"):
                figures = self._executions.get(kind)
                cells.append(
                    f"{figures['pav_tracking_error'][k] * 1e3:.2f} / {figures['pav_torque'][k]:.1f}" if figures else "-"
                )
            rows.append(f"| J{k + 1} | {cells[0]} | {cells[1]} |")
        self.execute.figures.content = (
            f"**{recording_id}**, PAV error [mrad] / torque [N m]\n\n"
            "| joint | demonstration | optimized |\n|---|---|---|\n" + "\n".join(rows)
        )
        self._set_status(f"{recording_id}: playing the {which} execution")

    def _play_execution(self) -> None:
        q, k = self._playback
        self._q_display = q[k]
        if k + 1 >= len(q):
            self._playback = None
            self.sim.reset(self._q_display)
            self._hand_to_tool()
        else:
            self._playback = (q, k + 1)

    # ---------------------------------------------------------------- guidance

    def _guide_step(self, intents: dict, elapsed: float) -> None:
        if self._guide is None:
            if self.result is None:
                self.intents.set(mode="teach")
                self._set_status("guidance needs an optimized path: optimize a recording first")
                return
            p, _ = self.sim.tool_pose()
            self._guide = GuidanceSession(self.server, self.model, self.result, intents["guide_method"], p, self.sim.q)
        guide = self._guide
        guide.switch(intents["guide_method"])
        self.guide.law.value = guide.method
        self._q_display = guide.step(intents["target_position"], max(elapsed, 1e-3), time.perf_counter())
        if self._ticks % 10 == 0 and len(guide.history) >= 2:
            history = np.array(guide.history)
            if self._phase_plot is None:
                with self.guide.phase_folder:
                    self._phase_plot = phase_plot(self.server.gui, history)
            else:
                self._phase_plot.data = (history[:, 0] - history[-1, 0], history[:, 1], history[:, 2])
        self.guide.text.content = (
            f"**Guiding {self.demo_id}** with **{guide.method}**: {GUIDE_LAWS[guide.method]}. "
            f"Phase s = {guide.s:.3f} m of {guide.path.length:.3f} m, s_dot = {guide.s_dot:.3f} m/s"
        )

    def _leave_guidance(self) -> None:
        guide, self._guide = self._guide, None
        guide.close()
        if self._phase_plot is not None:
            self._phase_plot.remove()
            self._phase_plot = None
        self.sim.reset(guide.q)
        self._hand_to_tool()
        self.guide.text.content = "Not guiding."
        self._set_status("back to teaching")

    # ---------------------------------------------------------------- export

    def _start_download(self, client, fmt: str, rate: float | None) -> None:
        if self.demo_id is None or self.stored is None or client is None:
            self.export.message.content = "**Nothing to export yet:** optimize a recording first."
            return
        stored, studio = self.stored, self.studio
        rec, result_id = stored.recording_id, stored.result_id
        exporters = {  # format -> (file suffix, whether the rate applies, the bytes)
            "csv": ("trajectory.csv", True, lambda: studio.trajectory_csv(rec, rate, True, result_id).encode()),
            "mcap": ("trajectory.mcap", True, lambda: studio.trajectory_mcap(rec, rate, result_id)),
            "json": ("report.json", False, lambda: json.dumps(studio.report(rec, result_id), indent=2).encode()),
        }
        suffix, rated, job = exporters[fmt]
        name = result_file_name(stored, suffix, rate if rated else None)

        self.export.message.content = f"Preparing `{name}`..."
        self._jobs.submit("download", job, tag=(client, name))

    # ---------------------------------------------------------------- status

    def _set_status(self, text: str) -> None:
        self.status = text
        self.recording.status.content = text

    def snapshot(self) -> dict:
        """What the scene shows now (GET /api/scene and the tests)."""
        pos = self.result.position if self.result is not None else None
        config = self.result.config if self.result is not None else self.wanted
        return {
            "recording": self.demo_id,
            "result_id": self.stored.result_id if self.stored is not None else None,
            "version": self.version,
            "status": self.status,
            "n_control_points": pos.spline.n_control_points if pos else None,
            "rho_min": config.rho_min,
            "rho_max": config.rho_max,
            "lambda": config.lam,
            "constraint": config.constraint.value,
            "max_violation_ratio": pos.max_violation_ratio if pos else None,
            "solve_ms": self.solve_ms,
            "tick_ms": 1e3 * self.tick_seconds,
            "scene_updates": self.updates,
            "recording_take": {
                "active": self.recorder.active,
                "samples": self.recorder.count,
                "seconds": self.recorder.elapsed,
            },
            "mode": "guide" if self._guide is not None else "teach",
            "guide_law": self._guide.method if self._guide is not None else None,
        }
