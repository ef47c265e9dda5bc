"""The recording shown and its optimizations: loading, live re-optimization, drawing, history.

Owned by the GUI loop (:class:`app.gui.studio_gui.StudioGui`): every method runs in its thread.
What reads files or computes for long runs in a worker and comes back as an outcome: loading a
recording (``load``) and optimizing it (``optimize``, newest wins: :mod:`app.gui.optimizing`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from app.errors import TeachingError
from app.gui import panels
from app.gui.optimizing import Job, LiveOptimization, same_config
from app.gui.parameters import PANEL_BY_NAME, ParameterError, config_parameters, panel_config, panel_values
from app.gui.placing import demo_reach
from app.gui.plots import PlotSet
from app.gui.result_view import ResultView, frame_points
from app.gui.worker import Outcome
from app.splines import OptimizationConfig
from app.splines.config import SCENE_TIME_BUDGET_S

__all__ = ["Loaded", "Results"]

log = logging.getLogger(__name__)

_STIFFNESS_SOURCE = {
    "stiffness": "stiffness column",
    "tolerance": "tolerance column",
    "uniform": "no stiffness column: uniform stiffness = the Stiffness slider",
}


@dataclass(frozen=True)
class Loaded:
    """A recording read by the loader: its demonstration and what the summary says of it."""

    recording_id: str
    demo: object
    semg_stiffness: bool
    first_unreachable: int | None = None  # the first sample the Panda's IK cannot reach at its placement


class Results:
    """The shown recording, its wanted parameters and its drawn optimization.

    Args:
        gui: the StudioGui (its server, studio, panels, workers and status line).
    """

    def __init__(self, gui) -> None:
        self.gui, self.studio = gui, gui.studio
        self.view = ResultView(gui.server)
        self.plots = PlotSet(gui.server.gui)
        self.demo_id: str | None = None
        self.demo = None
        self.result = None
        self.stored = None  # the StoredResult drawn (its result_id names the exports)
        self.wanted: OptimizationConfig = panel_config(
            panel_values(), OptimizationConfig(time_budget_s=SCENE_TIME_BUDGET_S)
        )
        self.live = LiveOptimization()
        self.version = 0  # increments each time new splines are drawn
        self.solve_ms = 0.0
        self.history_labels: dict[str, object] = {}
        self._history_key: tuple | None = None
        self._loading: str | None = None
        self._details = None  # the drawn result whose plots and history are still to be drawn
        self.far = (0, None)  # samples out of reach: of the demonstration, of the optimized path (None: not yet)
        self._effective: tuple | None = None  # (wanted, stiffness) -> the config with the uniform stiffness

    # ------------------------------------------------------------ selecting a recording

    def select(self, recording_id: str) -> None:
        """Load a recording in a worker; it is shown when it arrives (the newest selection wins).

        Choosing the recording already shown (and loaded) changes nothing: it is not optimized again.
        """
        if recording_id == self._loading or (recording_id == self.demo_id and self._loading is None):
            return
        self._loading = recording_id
        self.gui.set_status(f"{recording_id}: loading")
        self.gui.loader.submit("load", lambda: self._load(recording_id), tag=recording_id)

    def _load(self, recording_id: str) -> Loaded:  # a worker
        demo = self.studio.demonstration(recording_id)
        semg = self.studio.store.has_semg(recording_id) and self.studio.calibration is not None
        return Loaded(recording_id, demo, semg, demo_reach(demo, self.studio.placement(recording_id)))

    def loaded(self, outcome: Outcome) -> None:
        if outcome.tag != self._loading:
            return  # a newer selection is loading
        self._loading = None
        if outcome.error is not None:
            self.gui.set_status(f"{outcome.tag}: {outcome.error}")
            return
        self.show_demonstration(outcome.value)

    def show_demonstration(self, loaded: Loaded) -> None:
        gui, demo = self.gui, loaded.demo
        self.demo_id, self.demo, self.result, self.stored = loaded.recording_id, demo, None, None
        self.live.forget()
        gui.ensure_listed(loaded.recording_id)
        gui.recording.dropdown.value = gui.label_of(loaded.recording_id)
        self.studio.selection.update("gui", recording_id=loaded.recording_id)
        far = self.view.draw_demonstration(demo, loaded.first_unreachable)
        self.far = (far, None)
        gui.placing.show(loaded.recording_id, demo.position)
        gui.robot.show_task(loaded.recording_id)
        self.view.drop("tube", "approximating", "smoothing", "constrained", "compare", "collision")
        self.plots.clear()
        gui.motion.forget_executions()
        self.refresh_history()
        stiffness = "stiffness from its sEMG" if loaded.semg_stiffness else _STIFFNESS_SOURCE[demo.stiffness_source]
        reach = ""
        if far:
            first = loaded.first_unreachable
            reach = f"; **out of the Panda's reach from sample {first} (t = {demo.t[first]:.2f} s)** (magenta)"
        gui.recording.summary.content = (
            f"**{self.demo_id}**: {demo.n_samples} samples, {demo.duration:.1f} s, {stiffness}{reach}"
        )
        gui.set_status(f"{self.demo_id}: optimizing" + (f" ({far} samples out of reach)" if far else ""))

    def deleted(self, recording_id: str) -> None:
        if recording_id != self.demo_id:
            return
        self.view.clear()
        self.gui.robot.show_task(None)
        self.demo_id, self.demo, self.result, self.stored = None, None, None, None
        self.live.forget()
        self.refresh_history()
        self.studio.selection.update("gui", recording_id=None, result_id=None)
        self.plots.clear()
        self.gui.set_status(f"{recording_id} was deleted")

    # ------------------------------------------------------------ parameters and optimization

    def parameters(self, values: dict, apply: bool) -> None:
        """The panel's values (a slider moved, or Enter / Optimize when ``apply``): checked, then wanted.

        Validity is the declaration's, never the slider's drawn range: a value beyond the range, valid or
        refused, widens the slider so that its number box keeps the value as typed (it would clamp it to
        the range when it loses focus); the next value the loop shows narrows it back to the hint.
        """
        fields, message = self.gui.optimize.fields, self.gui.optimize.message
        for name, handle in fields.items():
            if _finite(values[name]):
                panels.widen(handle, float(values[name]))  # before the box loses focus: it keeps what was typed
        try:
            config = panel_config(values, self.wanted)
        except ParameterError as error:
            message.content = f"**Refused:** {error}"
            self._undo_non_finite(values)
            return
        if message.content:
            message.content = ""
        self.wanted = config
        self.show_lambda()
        if self.demo_id is None and self._loading is None:
            self.gui.set_status("select a recording first")
        elif apply and self.result is not None and same_config(self.result.config, self.effective(None)):
            self.gui.set_status(f"{self.demo_id}: already optimized with these values")

    def show_lambda(self) -> None:
        """lambda as a number under its log10 slider (as the page shows it)."""
        text = panels.lambda_text(self.wanted.lam)
        if self.gui.optimize.lam_text.content != text:
            self.gui.optimize.lam_text.content = text

    def _undo_non_finite(self, values: dict) -> None:
        """Never share a NaN with the other tabs: a non-finite field goes back to the wanted value."""
        shown = panel_values(self.wanted)
        for name, handle in self.gui.optimize.fields.items():
            if not _finite(values.get(name, 0.0)):
                panels.show_value(handle, shown[name], PANEL_BY_NAME[name])

    def effective(self, stiffness: float | None) -> OptimizationConfig:
        """The wanted config as it runs: a demonstration without stiffness takes the slider's (uniform)."""
        if self.demo is None or self.demo.stiffness_source != "uniform" or stiffness is None:
            return self.wanted
        key = (self.wanted, stiffness)
        if self._effective is None or self._effective[0] != key:  # validated once per change, not per tick
            self._effective = (key, replace(self.wanted, uniform_stiffness=stiffness))
        return self._effective[1]

    def maybe_optimize(self, stiffness: float) -> None:
        """Start the newest wanted optimization when none is in flight (called by the loop every pass)."""
        if self.demo_id is None or self._loading is not None:
            return
        shown = self.result.config if self.result is not None else None
        job = self.live.next_job(self.demo_id, self.effective(stiffness), shown)
        if job is None:
            return
        self._busy(True)
        c = job.config
        self.gui.set_status(
            f"{self.demo_id}: optimizing (rho {c.rho_min * 1e3:g}-{c.rho_max * 1e3:g} mm, lambda "
            f"{panels.number_text(c.lam)}, {c.constraint.value})"
        )
        self.gui.optimizer.submit(
            "optimize", lambda: self.studio.optimize(job.recording_id, job.config, origin="scene"), tag=job
        )

    def optimized(self, outcome: Outcome) -> None:
        job: Job = outcome.tag
        draw = self.live.finished(job, outcome.error is None)
        self._busy(self.live.in_flight is not None)
        if outcome.error is not None:
            if job.recording_id == self.demo_id:
                stale = " (the spline shown is for the values before)" if self.result is not None else ""
                self.gui.set_status(f"{job.recording_id}: optimization failed: {outcome.error}{stale}")
            return
        if draw and job.recording_id == self.demo_id:
            try:
                self.show_result(outcome.value)
            except Exception:
                self.live.draw_failed(job)  # the loop reports it; the same values are not optimized again
                raise

    def _busy(self, busy: bool) -> None:
        """The progress bar and Cancel while an optimization is in flight."""
        optimize = self.gui.optimize
        if optimize.progress.visible != busy:
            optimize.progress.visible = busy
            optimize.cancel.disabled = not busy

    def cancel(self) -> None:
        """Stop waiting: the result in flight is not drawn; the panel goes back to the shown values."""
        if self.live.in_flight is None:
            self.gui.set_status(f"{self.demo_id or 'studio'}: no optimization is running")
            return
        self.live.drew_other()
        if self.result is not None:
            self.wanted = replace(self.result.config, time_budget_s=SCENE_TIME_BUDGET_S)
            for name, value in panel_values(self.wanted).items():
                handle = self.gui.optimize.fields.get(name)
                if handle is not None:
                    panels.show_value(handle, value, PANEL_BY_NAME[name])
            self.show_lambda()
        self._busy(False)
        self.gui.set_status(f"{self.demo_id}: cancelled; the spline of version {self.version} stays")

    def show_result(self, stored) -> None:
        """Draw a stored result (only what changed), put its values in the panel, plot it, share it with the page."""
        gui, result = self.gui, stored.result
        self.view.draw_result(result)
        self.result, self.stored = result, stored
        self.version += 1
        pos = result.position
        self.solve_ms = 1e3 * result.compute_seconds  # the optimization's own time, as the page shows it
        values = panel_values(self.wanted)  # while a slider moves, an older result never moves it back
        for name, handle in gui.optimize.fields.items():
            panels.show_value(handle, values[name], PANEL_BY_NAME[name])
        self.show_lambda()
        if gui.optimize.constraint.value != str(values["constraint"]):
            gui.optimize.constraint.value = str(values["constraint"])
        gui.optimize.summary.content = (
            f"**{self.demo_id}** ({stored.result_id}): N + 1 = {pos.spline.n_control_points}, worst deviation / rho = "
            f"{pos.max_violation_ratio:.4f} (1 = at the tolerance), J2 = {pos.J2:.3g} m^2, "
            f"solved in {self.solve_ms:.0f} ms"
        )
        gui.set_status(f"{self.demo_id}: optimized (version {self.version})")
        self.studio.selection.update(
            "gui", recording_id=self.demo_id, parameters=config_parameters(result.config), result_id=stored.result_id
        )
        self._details = stored

    def show_details(self) -> None:
        """The plots, the history and the reach of the newest drawn result (the loop calls it after the scene
        update went out, in its own batch: the spline reaches the screen first)."""
        stored, self._details = self._details, None
        if stored is None or stored is not self.stored:
            return
        result = stored.result
        self.refresh_history()
        derivatives = result.position.spline.evaluate_derivatives(result.demonstration.u, 2)
        with self.gui.plots_folder:
            self.plots.show(result, derivatives)
        self.gui.placing.check_optimized(stored, self.version)

    @property
    def details_due(self) -> bool:
        return self._details is not None

    def restore(self, label: str | None) -> None:
        stored = self.history_labels.get(label) if label else None
        if stored is not None:
            self.live.drew_other()  # newer than anything in flight
            self.wanted = stored.result.config
            self.show_result(stored)

    def compare(self, label: str | None) -> None:
        stored = self.history_labels.get(label) if label else None
        self.view.draw_compare(stored.result if stored is not None else None)

    def follow(self, selection) -> None:
        """The page chose a recording, parameters or a result: the scene shows the same."""
        if selection.recording_id is None or selection.recording_id != self.demo_id:
            if selection.recording_id is not None:
                self.select(selection.recording_id)
            return
        if selection.parameters:
            try:
                self.wanted = replace(
                    OptimizationConfig.from_mapping(config_parameters(self.wanted) | selection.parameters),
                    time_budget_s=SCENE_TIME_BUDGET_S,
                )
            except TeachingError as error:
                self.gui.set_status(f"the page's parameters were refused: {error}")
        if selection.result_id is not None and (self.stored is None or self.stored.result_id != selection.result_id):
            try:
                stored = self.studio.result(self.demo_id, selection.result_id)
            except TeachingError as error:
                self.gui.set_status(f"{self.demo_id}: {error}")
                return
            self.live.drew_other()
            self.wanted = replace(stored.result.config, time_budget_s=SCENE_TIME_BUDGET_S)
            self.show_result(stored)

    def frame(self, client) -> None:
        if self.demo is not None:
            frame_points(self.gui.server, self.demo.position, [client] if client else None)

    # ------------------------------------------------------------ history

    def refresh_history(self) -> None:
        """Rebuild the History menu and table, only when the history or the shown result changed."""
        results = []
        if self.demo_id is not None:
            try:
                results = self.studio.history(self.demo_id)
            except TeachingError as error:
                log.info("history of %s: %s", self.demo_id, error)
        key = (self.demo_id, tuple(r.result_id for r in results), self.stored.result_id if self.stored else None)
        if key == self._history_key:
            return
        self._history_key = key
        labels = [_history_label(k, r) for k, r in enumerate(results)][::-1]
        self.history_labels = dict(zip(labels, results[::-1], strict=True))
        self.gui.history.choice.options = labels or ["(none yet)"]
        rows = "\n".join(_history_row(k, r, r.result is self.result) for k, r in enumerate(results))
        header = (
            "| # | rho [mm] | lambda | constraint | N+1 | worst dev/rho [1] | J2 [m^2] | ms | |\n"
            "|---|---|---|---|---|---|---|---|---|\n"
        )
        self.gui.history.table.content = header + rows if results else ""


def _history_label(k: int, stored) -> str:
    c, pos = stored.result.config, stored.result.position
    return (
        f"#{k + 1} {stored.result_id}: rho {c.rho_min * 1e3:g}-{c.rho_max * 1e3:g} mm, lambda {c.lam:.0e}, "
        f"{c.constraint.value}, N+1 {pos.spline.n_control_points}, worst {pos.max_violation_ratio:.3f}, "
        f"J2 {pos.J2:.3g} m^2, {stored.result.compute_seconds * 1e3:.0f} ms"
    )


def _history_row(k: int, r, shown: bool) -> str:
    c, pos = r.result.config, r.result.position
    return (
        f"| {k + 1} | {c.rho_min * 1e3:g}-{c.rho_max * 1e3:g} | {c.lam:.0e} | {c.constraint.value} | "
        f"{pos.spline.n_control_points} | {pos.max_violation_ratio:.3f} | {pos.J2:.3g} | "
        f"{r.result.compute_seconds * 1e3:.0f} |"
        f"{' **shown**' if shown else ''} |"
    )


def _finite(value) -> bool:
    """Whether a panel value is a finite number."""
    try:
        return bool(np.isfinite(float(value)))
    except (TypeError, ValueError):
        return False
