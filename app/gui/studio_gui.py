"""The viser studio: composition of the panels and views, and the one loop that owns them.

One concurrency model:
- Callbacks (viser runs them in a thread pool) only record intents: continuous values and typed
  requests (:mod:`app.gui.state`, :mod:`app.gui.requests`). Recording one wakes the loop.
- One loop thread owns the simulation, the views and every widget. It steps the simulated Panda
  at a fixed rate (``TICK_S``, simulated time keeps up with the wall clock) and, woken between
  ticks, answers requests and outcomes at once (a slider's new spline does not wait for a tick).
  Every scene update goes out inside ``server.atomic()``.
- Workers (:mod:`app.gui.worker`) do what reads files or takes long: loading a recording, the
  sEMG replay, optimizations (one in flight, the newest pending: :mod:`app.gui.optimizing`),
  executions, exports, the live stream's buttons. They own nothing; each result reaches the loop
  once, through one queue.
- The loop publishes an immutable :class:`~app.gui.snapshot.SceneSnapshot` after each pass, which
  ``GET /api/scene`` reads from any thread.
The scene and the panels are shared by every browser tab (``server.scene`` / ``server.gui``); only
the first-run guide (Help) and downloads go to one tab. The Studio (recordings, results,
calibration) has its own lock.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable

from app.errors import TeachingError
from app.gui import panels, use_panels
from app.gui import requests as ask
from app.gui.exporting import Exports
from app.gui.live_panel import build_live_panel
from app.gui.motion import LIVE_SOURCE, Motion
from app.gui.placing import Placing
from app.gui.results import Results
from app.gui.robot_view import RobotView
from app.gui.scene import wxyz_from_matrix
from app.gui.snapshot import SceneSnapshot
from app.gui.state import Intents
from app.gui.stiffness import StiffnessReader
from app.gui.worker import Outcome, Worker
from app.robot import PandaModel
from app.studio import Studio

__all__ = ["StudioGui"]

logger = logging.getLogger(__name__)

TICK_S = 0.02  # 50 scene updates a second; physics catches up with the wall clock each tick
MAX_CATCH_UP_S = 0.1  # after a stall, simulated time skips ahead at most this much per tick
PANEL_WIDTH_PX = 300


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
        self.updates = 0  # ticks whose scene updates were pushed to the clients
        self.tick_seconds = 0.0
        self.status = "ready"
        self._ticks = 0
        self._snapshot = SceneSnapshot()
        outcomes: queue.Queue[Outcome] = queue.Queue()
        self._outcomes = outcomes
        wake = self.intents.wake
        self.optimizer = Worker("studio-optimize", outcomes, wake)
        self.loader = Worker("studio-load", outcomes, wake)  # recordings, replays, lists: every file read
        self.jobs = Worker("studio-jobs", outcomes, wake)  # executions and exports
        self.live_jobs = Worker("studio-live", outcomes, wake)  # the Live panel's buttons (may wait for a stream)
        self._build()
        self._handlers: dict[type, Callable] = {
            ask.Select: lambda r: self.results.select(self.id_of(r.recording_id)),
            ask.Save: lambda r: self.motion.save(r.name, self._live_take()),
            ask.Discard: lambda r: self.motion.discard(),
            ask.Optimize: lambda r: self.results.parameters(r.values, apply=True),
            ask.PanelValues: lambda r: self.results.parameters(r.values, apply=False),
            ask.Execute: lambda r: self.motion.start_execution(r.which, r.host),
            ask.Cancel: lambda r: self.results.cancel(),
            ask.Download: self.exports.download,
            ask.ResetHand: lambda r: self.motion.hand_to_tool(),
            ask.Frame: lambda r: self.results.frame(r.client),
            ask.Place: lambda r: self.placing.place(r),
            ask.Seek: lambda r: setattr(self.replay, "time", r.seconds),
            ask.Toggle: self._toggle,
            ask.Restore: lambda r: self.results.restore(r.label),
            ask.Compare: lambda r: self.results.compare(r.label),
            ask.SelectionChanged: lambda r: self.results.follow(r.selection),
            ask.Refused: self._refused,
            ask.StudioEvent: self._studio_event,
            ask.Help: lambda r: panels.show_first_run_guide(r.client),
            ask.LiveAction: lambda r: self.live_jobs.submit("live", r.run, tag=r.name),
        }
        self._outcome_handlers: dict[str, Callable[[Outcome], None]] = {
            "optimize": self.results.optimized,
            "load": self.results.loaded,
            "reach": self.placing.reach_found,
            "demo reach": self.placing.demo_reach_found,
            "replay": self.sigma.replay_loaded,
            "lists": self._lists_loaded,
            "save": self.motion.saved,
            "execute": lambda o: self.motion.finish_execution(o, TICK_S),
            "download": self.exports.downloaded,
            "live": self._live_done,
        }
        studio.listeners.append(self._on_studio_event)
        studio.selection.listeners.append(self._on_selection)
        if initial is not None:
            self.intents.request(ask.Select(initial))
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
        self.motion = Motion(self)
        p, R = self.motion.sim.tool_pose()
        self.robot.build(self.motion.sim.q, p, wxyz_from_matrix(R))
        panels.bind_hand(self.robot.hand, self.intents)
        self.sigma = StiffnessReader(self)
        self.replay = self.sigma.replay
        self.help = panels.help_panel(gui, self.intents)
        self._labels: dict[str, str] = {}  # recording id -> the name the menus show
        self._ids: dict[str, str] = {}  # and back
        labels, semg_labels = self._label(self._lists())  # the constructor's thread, not the loop's
        self.recording = panels.recording_panel(gui, self.intents, labels)
        self.stiffness = panels.stiffness_panel(gui, self.intents, semg_labels)
        with gui.add_folder("Live sEMG", expand_by_default=False):
            self.live = build_live_panel(gui, self.studio, run=self._live_action)
        self.add_stiffness_source(LIVE_SOURCE, self.live.stiffness)
        self.teach = panels.teach_panel(gui, self.intents)
        self.optimize = panels.optimize_panel(gui, self.intents)
        self.history = panels.history_panel(gui, self.intents)
        self.show = panels.show_panel(gui, self.intents.request)
        panels.legend_panel(gui)
        self.plots_folder = panels.plots_panel(gui)
        self.execute = use_panels.execute_panel(gui, self.intents)
        self.guide = use_panels.guide_panel(gui, self.intents)
        self.export = use_panels.export_panel(gui, self.intents)
        self.results = Results(self)
        self.placing = Placing(self)
        self.exports = Exports(self)

    def add_stiffness_source(self, name: str, read: Callable[[], float | None]) -> None:
        """Offer another stiffness source in the Stiffness panel (call while building, before the loop runs).

        Args:
            name: the name shown in the Source menu.
            read: called by the loop each tick; sigma in [0, 1], or None when it has no data (the slider's
                value is used then).
        """
        self.sigma.sources[name] = read
        self.stiffness.source.options = [*panels.STIFFNESS_SOURCES, *self.sigma.sources]

    def _live_action(self, name: str, run: Callable[[], None]) -> None:
        self.intents.request(ask.LiveAction(name, run))

    def _on_studio_event(self, event: str, recording_id: str | None) -> None:
        """Called by the Studio from any thread: recorded as a request for the loop."""
        self.intents.request(ask.StudioEvent(event, recording_id))

    def _on_selection(self, selection) -> None:
        """The page changed the shared selection (any thread): the loop follows it."""
        if selection.source != "gui":
            self.intents.request(ask.SelectionChanged(selection))

    def _lists(self) -> list[tuple[str, str, bool]]:
        """(id, name, has sEMG) of every recording (a worker's job: it lists the folder)."""
        return [(e.id, e.name, e.has_semg) for e in self.studio.store.list()]

    def _label(self, entries: list[tuple[str, str, bool]]) -> tuple[list[str], list[str]]:
        """The menus show names (the id only where two share a name); returns the labels and those with sEMG."""
        names = [name for _, name, _ in entries]
        labels = {rid: (name if names.count(name) == 1 else f"{name} ({rid})") for rid, name, _ in entries}
        self._labels, self._ids = labels, {label: rid for rid, label in labels.items()}
        return list(labels.values()), [labels[rid] for rid, _, semg in entries if semg]

    def label_of(self, recording_id: str) -> str:
        return self._labels.get(recording_id, recording_id)

    def id_of(self, label: str | None) -> str | None:
        return self._ids.get(label, label)

    # The shown state, for tests and the bench (the loop owns it; read it, never write it).
    sim = property(lambda self: self.motion.sim)
    recorder = property(lambda self: self.motion.recorder)
    result = property(lambda self: self.results.result)
    demo = property(lambda self: self.results.demo)
    version = property(lambda self: self._snapshot.version)  # as published: the snapshot says the same
    wanted = property(lambda self: self.results.wanted)

    # ---------------------------------------------------------------- loop

    def stop(self) -> None:
        self._running = False
        self.intents.wake.set()
        self._thread.join(timeout=2.0)
        for worker in (self.optimizer, self.loader, self.jobs, self.live_jobs):
            worker.stop()

    def _loop(self) -> None:
        next_tick = last = time.perf_counter()
        failure = None
        while self._running:
            started = time.perf_counter()
            tick = started >= next_tick
            try:
                if tick:
                    elapsed, last = min(started - last, MAX_CATCH_UP_S), started
                    self._tick(elapsed)
                else:
                    self._pass(None)
                failure = None
            except Exception as error:  # a bug: keep its traceback, tell the user, keep the studio running
                if repr(error) != failure:  # once per distinct failure, not 50 times a second
                    logger.exception("studio loop pass failed")
                failure = repr(error)
                self.set_status("internal error in the studio loop; the traceback is in the log")
            self._publish()
            if tick:
                self.tick_seconds = time.perf_counter() - started
                next_tick += TICK_S
                if next_tick < time.perf_counter():
                    next_tick = time.perf_counter()
            delay = next_tick - time.perf_counter()
            if delay > 0 and self.intents.wake.wait(delay):
                self.intents.wake.clear()

    def _tick(self, elapsed: float) -> None:
        """A fixed-rate tick: requests and outcomes, then the simulation and the redraw of the robot."""
        self._pass(elapsed)
        self._ticks += 1

    def _pass(self, elapsed: float | None) -> None:
        """Answer the requests and outcomes; on a tick (``elapsed`` given) also step and redraw.

        Three batches, each flushed at once (viser otherwise holds a batch up to a 60 Hz window): what
        the requests and outcomes changed (a new spline), then the simulation's redraw, then the plots
        and History of a result drawn before this pass.
        """
        self.intents.wake.clear()
        details_due = self.results.details_due
        intents, requests = self.intents.take()
        answered = bool(requests)
        with self.server.atomic():
            for request in requests:
                self._isolated(self._handlers[type(request)], request)
            while True:
                try:
                    outcome = self._outcomes.get_nowait()
                except queue.Empty:
                    break
                answered = True
                self._isolated(self._outcome_handlers[outcome.kind], outcome)
            self.results.maybe_optimize(float(intents["stiffness"]))
        if answered:
            self.server.flush()
        if elapsed is None:
            return
        with self.server.atomic():
            stiffness = self.sigma.read(intents, elapsed)
            self.motion.step(intents, stiffness, elapsed, self._ticks)
            self.robot.update(self.motion.q_display)
            self.sigma.show(intents, self._ticks)
            self.live.refresh()
            self.updates += 1
        if details_due and self.results.details_due:  # never in the pass that drew the spline
            with self.server.atomic():
                self.results.show_details()
            self.server.flush()

    def _isolated(self, handle, item) -> None:
        """Handle one request or outcome; a failure is reported and never drops the others of the pass."""
        try:
            handle(item)
        except TeachingError as error:
            self.set_status(f"{self.results.demo_id or 'studio'}: {error}")
        except Exception:  # a bug: keep its traceback, go on with the next request
            logger.exception("studio request %r failed", item)
            self.set_status("internal error (the traceback is in the log); the studio goes on")

    # ---------------------------------------------------------------- requests

    def _toggle(self, request: ask.Toggle) -> None:
        if request.name == "robot":
            self.robot.set_visible(request.visible)
        elif request.name == "task":
            self.robot.show_task(visible=request.visible)
        else:
            self.results.view.set_visible(request.name, request.visible)

    def _refused(self, request: ask.Refused) -> None:
        if request.undo is not None:
            handle, value = request.undo
            handle.value = value
        self.set_status(f"refused: {request.message}")

    def _studio_event(self, request: ask.StudioEvent) -> None:
        event, recording_id = request.event, request.recording_id
        if event in ("recording", "deleted"):
            self.loader.submit("lists", self._lists, tag=event)
        if event == "recording" and recording_id is not None and recording_id != self.results.demo_id:
            self.results.select(recording_id)  # a saved or uploaded recording appears in the scene
        elif event == "deleted":
            self.results.deleted(recording_id)
        elif event == "placement":
            self.placing.changed(recording_id)
        elif event == "optimized" and recording_id == self.results.demo_id:
            self.results.refresh_history()  # the page's optimizations are listed; the scene follows the selection
        elif event == "calibration":
            self.replay.forget()  # replay again with the new calibration

    def _lists_loaded(self, outcome: Outcome) -> None:
        if outcome.error is not None:
            self.set_status(f"listing the recordings failed: {outcome.error}")
            return
        labels, semg_labels = self._label(outcome.value)
        self.recording.dropdown.options = labels or [panels.NO_RECORDING]
        self.stiffness.semg_file.options = semg_labels or [panels.NO_RECORDING]

    def ensure_listed(self, recording_id: str) -> None:
        """A recording shown before the lists caught up is offered in the menu at once."""
        options = list(self.recording.dropdown.options)
        if self.label_of(recording_id) not in options:
            self._labels.setdefault(recording_id, recording_id)
            self._ids.setdefault(recording_id, recording_id)
            others = [o for o in options if o != panels.NO_RECORDING]
            self.recording.dropdown.options = [*others, self.label_of(recording_id)]

    def _live_take(self) -> bool:
        return self.sigma.source == LIVE_SOURCE and self.live.stiffness() is not None

    def _live_done(self, outcome: Outcome) -> None:
        if outcome.error is not None:
            self.set_status(f"live sEMG {outcome.tag}: {outcome.error}")

    # ---------------------------------------------------------------- status

    def set_status(self, text: str) -> None:
        self.status = text
        if self.recording.status.content != text:  # every widget write is a message to every tab
            self.recording.status.content = text

    def _publish(self) -> None:
        results, motion = self.results, self.motion
        result = results.result
        pos = result.position if result is not None else None
        config = result.config if result is not None else results.wanted
        self._snapshot = SceneSnapshot(
            recording=results.demo_id,
            result_id=results.stored.result_id if results.stored is not None else None,
            version=results.version,
            status=self.status,
            n_control_points=pos.spline.n_control_points if pos else None,
            rho_min=config.rho_min,
            rho_max=config.rho_max,
            lam=config.lam,
            constraint=config.constraint.value,
            max_violation_ratio=pos.max_violation_ratio if pos else None,
            solve_ms=results.solve_ms,
            tick_ms=1e3 * self.tick_seconds,
            scene_updates=self.updates,
            take_active=motion.recorder.active,
            take_samples=motion.recorder.count,
            take_seconds=motion.recorder.elapsed,
            mode="guide" if motion.guide is not None else "teach",
            guide_law=motion.guide.method if motion.guide is not None else None,
            optimizing=results.live.in_flight is not None,
            out_of_reach=results.far[0],
            optimized_out_of_reach=results.far[1],
        )

    def snapshot(self) -> dict:
        """What the scene shows now (GET /api/scene and the tests): the newest published snapshot."""
        return self._snapshot.to_dict()
