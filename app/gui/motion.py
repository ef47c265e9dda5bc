"""What moves the Panda in the studio: teaching (with takes), execution playback and guidance.

Owned by the GUI loop: every method runs in its thread. Executions run in the jobs worker and come
back as outcomes; their joint paths are then played back at the loop's rate.
"""

from __future__ import annotations

import re
import time
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from app.demonstration import DEMONSTRATION_RATE_HZ
from app.errors import TeachingError
from app.gui.guidance import GUIDE_LAWS, GuidanceSession
from app.gui.plots import phase_plot
from app.gui.recorder import TakeRecorder
from app.gui.worker import Outcome
from app.robot import PandaModel, SimulatedHuman, TeachingSimulation

__all__ = ["LIVE_SOURCE", "Motion"]

LIVE_SOURCE = "live sEMG"
TRAIL_EVERY = 5  # ticks between redraws of the recording trail


_HOST = re.compile(r"[A-Za-z0-9][A-Za-z0-9.\-:]{0,252}")  # a host name, an IPv4 or an IPv6 address


def robot_run(result, which: str, placement, host: str):
    """A worker's job: the raw demonstration or the scaled export through libfranka (app.robot.franka)."""
    from app.robot import ExportConfig, robot_trajectory, shared_model
    from app.robot.franka import execute_on_robot, execute_samples_on_robot, robot_limits
    from app.robot.kinematics import demonstration_joints

    model = shared_model()
    if which == "raw":
        demo = result.demonstration
        return execute_samples_on_robot(host, model, demo.t, demonstration_joints(model, demo, placement))
    export = ExportConfig("scaled", placement=placement, rate_hz=1000.0)
    trajectory = robot_trajectory(result, export, model, robot_limits())
    if trajectory.collisions:
        hit = trajectory.collisions[0]
        raise TeachingError(f"not sent: the Panda would collide at t = {hit['t']:.2f} s ({' with '.join(hit['pair'])})")
    if not trajectory.has_joints:
        raise TeachingError(f"not sent: {trajectory.first_unreachable.describe()}")
    run = execute_on_robot(host, trajectory.columns["t"], trajectory.joint_positions, trajectory.joint_velocities)
    return run.with_model_torques(model)


class Motion:
    """The simulated Panda and what drives it.

    Args:
        gui: the StudioGui (its server, model, panels, workers, results and status line).
    """

    def __init__(self, gui) -> None:
        self.gui = gui
        self.model: PandaModel = gui.model
        self.sim = TeachingSimulation(self.model)
        self.human = SimulatedHuman(seed=0)
        self.recorder = TakeRecorder(DEMONSTRATION_RATE_HZ)
        self.q_display = self.sim.q
        self.guide: GuidanceSession | None = None
        self.executions: dict[str, dict] = {}
        self._playback: tuple[np.ndarray, int] | None = None
        self._orientation_taught = False
        self._phase_plot = None
        self._execution_model: PandaModel | None = None  # the jobs thread's own model (Pinocchio data is not shared)

    # ------------------------------------------------------------ each tick

    def step(self, intents: dict, stiffness: float, elapsed: float, tick: int) -> None:
        if not intents["recording"] and self.recorder.active:
            # Before anything moves the simulated clock (guidance resets it): the take ends where it was.
            self.recorder.stop(self.sim.time)
            self.gui.set_status(f"take stopped: {self.recorder.count} samples; name it and Save, or Discard")
            self.gui.results.view.draw_trail(np.array(self.recorder.position) if self.recorder.count else None)
        if self._playback is not None:
            self._play_execution()
        elif intents["mode"] == "guide":
            self._guide_step(intents, elapsed, tick)
        else:
            if self.guide is not None:
                self._leave_guidance()
            self._teach_step(intents, stiffness, elapsed)
        self._show_take(tick)

    def _teach_step(self, intents: dict, stiffness: float, elapsed: float) -> None:
        sim = self.sim
        if intents["teach_orientation"] != self._orientation_taught:
            # Locked (first experiment) or taught (second): the controller and the gizmo follow the choice.
            self._orientation_taught = intents["teach_orientation"]
            sim.config = replace(sim.config, lock_orientation=not self._orientation_taught)
            sim.locked_rotation = sim.tool_pose()[1]
            self.gui.robot.offer_rotation(self._orientation_taught)
        if intents["recording"] and not self.recorder.active:
            self.recorder.start(sim.time)
            self.gui.set_status("recording a take: drag the hand, then Stop")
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
        self.q_display = sim.q

    def _show_take(self, tick: int) -> None:
        rec, take = self.recorder, self.gui.teach.take
        label = "Recording... (Stop ends the take)" if rec.active else "Record"
        if self.gui.teach.record.label != label:  # the button shows that it records
            self.gui.teach.record.label = label
        if rec.active:
            take.content = f"**recording** {rec.elapsed:.1f} s, {rec.count} samples ({rec.rate_hz:g} Hz)"
            if tick % TRAIL_EVERY == 0 and rec.count >= 2:
                self.gui.results.view.draw_trail(np.array(rec.position))
        elif rec.count:
            text = f"take: {rec.elapsed:.1f} s, {rec.count} samples, not saved"
            if take.content != text:
                take.content = text
        elif take.content != "no take":
            take.content = "no take"

    # ------------------------------------------------------------ takes

    def save(self, name: str, live: bool) -> None:
        """Store the take (the file is written by a worker; ``saved`` gets its outcome)."""
        gui = self.gui
        if self.recorder.count < 4:
            gui.set_status("nothing to save: record a take of at least 4 samples first")
            return
        self.recorder.stop(self.sim.time)
        gui.intents.set(recording=False)
        demo = self.recorder.demonstration(with_orientation=self._orientation_taught, on_clock=live)
        studio, label = gui.studio, name or "demonstration"
        save = studio.save_live_take if live else studio.save_demonstration  # live: with the take's raw sEMG
        gui.set_status(f"saving the take as {label!r}")
        gui.loader.submit("save", lambda: save(demo, label), tag=self.recorder.count)

    def saved(self, outcome: Outcome) -> None:
        gui = self.gui
        if outcome.error is not None:
            gui.set_status(f"take not saved: {outcome.error}")
            return
        entry = outcome.value
        if self.recorder.count == outcome.tag and not self.recorder.active:  # the take saved, not a newer one
            self.recorder.clear()
            gui.results.view.draw_trail(None)
        gui.set_status(f"saved {entry.id} ({entry.n_samples} samples at {self.recorder.rate_hz:g} Hz)")
        if entry.id != gui.results.demo_id:
            gui.results.select(entry.id)

    def discard(self) -> None:
        self.recorder.clear()
        self.gui.intents.set(recording=False)
        self.gui.results.view.draw_trail(None)
        self.gui.set_status("take discarded")

    def hand_to_tool(self) -> None:
        p, R = self.sim.tool_pose()
        self.sim.hand.position, self.sim.hand.rotation = p, R
        self.gui.intents.set(target_position=None, target_wxyz=None)
        self.gui.robot.put_hand(p, R)
        self.gui.set_status("hand put back on the tool")

    # ------------------------------------------------------------ execution

    def start_execution(self, which: str, host: str | None = None) -> None:
        gui, results = self.gui, self.gui.results
        if results.result is None:
            gui.set_status("optimize a demonstration first")
            return
        if host is not None and not _HOST.fullmatch(host):
            gui.set_status(f"robot host must be a host name or an IP address, got {host!r}")
            return
        if gui.jobs.busy("execute"):
            gui.set_status("an execution is already running")
            return
        result, recording_id = results.result, results.demo_id
        gui.intents.set(recording=False)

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

        if host is not None:
            placement = gui.studio.placement(recording_id)
            run = lambda: robot_run(result, which, placement, host)  # noqa: E731
        where = f"through libfranka on {host}" if host else "on the simulated Panda"
        gui.set_status(f"{recording_id}: executing the {which} trajectory {where}")
        gui.jobs.submit("execute", run, tag=(recording_id, which))

    def finish_execution(self, outcome: Outcome, tick_s: float) -> None:
        gui = self.gui
        recording_id, which = outcome.tag
        if outcome.error is not None:
            gui.set_status(f"{recording_id}: execution of the {which} trajectory failed: {outcome.error}")
            return
        if recording_id != gui.results.demo_id:
            return
        log = outcome.value
        self.executions[which] = log.pav()
        errors = self.executions[which].get("errors") or []
        stride = max(1, int(round(tick_s / self.model.timestep)))
        self._playback = (log.q[::stride], 0)
        rows = []
        for k in range(7):
            cells = []
            for kind in ("raw", "optimized"):
                figures = self.executions.get(kind)
                cells.append(
                    f"{figures['pav_tracking_error'][k] * 1e3:.2f} / {figures['pav_torque'][k]:.1f}" if figures else "-"
                )
            rows.append(f"| J{k + 1} | {cells[0]} | {cells[1]} |")
        gui.execute.figures.content = (
            f"**{recording_id}**, PAV error [mrad] / torque [N m]\n\n"
            "| joint | demonstration | optimized |\n|---|---|---|\n" + "\n".join(rows)
        ) + "".join(f"\n\n**libfranka:** {error.splitlines()[0]}" for error in errors)
        gui.set_status(f"{recording_id}: playing the {which} execution")

    def forget_executions(self) -> None:
        self.executions.clear()
        self.gui.execute.figures.content = ""

    def _play_execution(self) -> None:
        q, k = self._playback
        self.q_display = q[k]
        if k + 1 >= len(q):
            self._playback = None
            self.sim.reset(self.q_display)
            self.hand_to_tool()
            self.gui.set_status(f"{self.gui.results.demo_id}: execution played; the figures are in Execute")
        else:
            self._playback = (q, k + 1)

    # ------------------------------------------------------------ guidance

    def _guide_step(self, intents: dict, elapsed: float, tick: int) -> None:
        gui = self.gui
        if self.guide is None:
            if gui.results.result is None:
                gui.intents.set(mode="teach")
                gui.set_status("guidance needs an optimized path: optimize a recording first")
                return
            p, _ = self.sim.tool_pose()
            self.guide = GuidanceSession(
                gui.server, self.model, gui.results.result, intents["guide_method"], p, self.sim.q
            )
        guide = self.guide
        guide.switch(intents["guide_method"])
        if gui.guide.law.value != guide.method:
            gui.guide.law.value = guide.method
        self.q_display = guide.step(intents["target_position"], max(elapsed, 1e-3), time.perf_counter())
        if tick % 10 == 0 and len(guide.history) >= 2:
            history = np.array(guide.history)
            if self._phase_plot is None:
                with gui.guide.phase_folder:
                    self._phase_plot = phase_plot(gui.server.gui, history)
            else:
                self._phase_plot.data = (history[:, 0] - history[-1, 0], history[:, 1], history[:, 2])
        gui.guide.text.content = (
            f"**Guiding {gui.results.demo_id}** with **{guide.method}**: {GUIDE_LAWS[guide.method]}. "
            f"Phase s = {guide.s:.3f} m of {guide.path.length:.3f} m, s_dot = {guide.s_dot:.3f} m/s"
        )

    def _leave_guidance(self) -> None:
        guide, self.guide = self.guide, None
        guide.close()
        if self._phase_plot is not None:
            self._phase_plot.remove()
            self._phase_plot = None
        self.sim.reset(guide.q)
        self.hand_to_tool()
        self.gui.guide.text.content = "Not guiding."
        self.gui.set_status("back to teaching")
