"""The studio's panels: each function builds one folder's widgets and binds their callbacks to intents.

Callbacks run in viser's thread pool and only record intents (:class:`app.gui.state.Intents`,
typed requests of :mod:`app.gui.requests`); the loop reads them, checks them and owns every widget
and the scene. Values that arrive over the websocket are checked like HTTP input before they reach
the simulation: the loop refuses a non-finite or out-of-range value with a message. Assignments
made by the loop itself (``event.client is None``) are not user input and record nothing. One
exception: the virtual hand's pose is checked in viser's event loop, before viser shares it with
the other tabs, so that no tab ever sees a NaN pose.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from app.gui import requests as ask
from app.gui.parameters import PANEL_PARAMETERS, panel_values
from app.gui.result_view import SPLINES, legend_html
from app.gui.state import Intents
from app.guide import GUIDE_TITLE, guide_markdown
from app.splines import ConstraintType

__all__ = [
    "NO_RECORDING",
    "STIFFNESS_SOURCES",
    "help_panel",
    "lambda_text",
    "number_text",
    "history_panel",
    "legend_panel",
    "optimize_panel",
    "plots_panel",
    "recording_panel",
    "show_first_run_guide",
    "show_panel",
    "from_user",
    "stiffness_panel",
    "teach_panel",
]

NO_RECORDING = "(none)"
STIFFNESS_SOURCES = ["slider", "sEMG replay"]  # the live-sEMG panel appends its own source
WORKSPACE_M = 2.0  # the hand may be dragged anywhere within this distance of the base [m]


def from_user(event) -> bool:
    """Whether an update came from a browser (the loop's own assignments have no client)."""
    return event.client is not None


def help_panel(gui, intents: Intents) -> SimpleNamespace:
    """A Help button that reopens the first-run guide, for the tab that asks."""
    button = gui.add_button("Help: first steps", hint="Teach, say how precise, optimize, export: the four steps.")

    @button.on_click
    def _(event) -> None:
        if event.client is not None:
            intents.request(ask.Help(event.client))

    return SimpleNamespace(button=button)


def show_first_run_guide(client) -> None:
    """Open the first-run guide in one tab (a modal with a close button)."""
    with client.gui.add_modal(f"Teaching studio: {GUIDE_TITLE.lower()}") as modal:
        client.gui.add_markdown(guide_markdown())
        close = client.gui.add_button("Got it")

    @close.on_click
    def _(_event) -> None:
        modal.close()


def recording_panel(gui, intents: Intents, options: list[str]) -> SimpleNamespace:
    """The selected recording, the studio's status line, and framing the path."""
    with gui.add_folder("Recording"):
        dropdown = gui.add_dropdown(
            "Demonstration",
            options or [NO_RECORDING],
            hint="The recording shown, optimized and exported, by its name. The page's list selects the same one.",
        )
        status = gui.add_markdown("ready")
        summary = gui.add_markdown("")
        frame = gui.add_button("Frame path", hint="Point the camera at the whole demonstration.")

    @dropdown.on_update
    def _(event) -> None:
        if from_user(event) and dropdown.value != NO_RECORDING:
            intents.request(ask.Select(dropdown.value))

    @frame.on_click
    def _(event) -> None:
        intents.request(ask.Frame(event.client))

    return SimpleNamespace(dropdown=dropdown, status=status, summary=summary)


def stiffness_panel(gui, intents: Intents, semg_files: list[str]) -> SimpleNamespace:
    """Where the teaching stiffness comes from: the slider, or a replayed sEMG file."""
    with gui.add_folder("Stiffness", expand_by_default=False):
        source = gui.add_dropdown(
            "Source",
            list(STIFFNESS_SOURCES),
            initial_value="slider",
            hint="slider: you set the stiffness by hand; sEMG replay: a recorded armband signal drives it.",
        )
        slider = gui.add_slider(
            "Stiffness",
            0.0,
            1.0,
            0.01,
            0.0,
            hint="sigma in [0, 1]: 1 = very stiff arm (narrow tolerance), 0 = relaxed.",
        )
        semg_file = gui.add_dropdown(
            "sEMG file",
            semg_files or [NO_RECORDING],
            hint="The recording whose sEMG is replayed (needs an MVC calibration).",
        )
        play = gui.add_button("Play / pause", hint="Start or pause the sEMG replay.")
        seek = gui.add_slider("Seek [s]", 0.0, 60.0, 0.1, 0.0, hint="Jump to a time of the sEMG file.")
        gauge = gui.add_progress_bar(0.0, color="blue")
        gauge_text = gui.add_markdown("sigma = 0.00 (relaxed)")
        gui.add_markdown("The bar is the stiffness you apply now (the paper's vibrotactile feedback).")
    if semg_files:
        intents.set(replay_file=semg_files[0])

    @source.on_update
    def _(event) -> None:
        if from_user(event):
            intents.set(source=source.value)

    @slider.on_update
    def _(event) -> None:
        if not from_user(event):
            return
        value = float(slider.value)
        if not math.isfinite(value) or not 0.0 <= value <= 1.0:
            intents.request(ask.Refused(f"stiffness must be between 0 and 1, got {value}", (slider, 0.0)))
            return
        intents.set(stiffness=value)

    @semg_file.on_update
    def _(event) -> None:
        if from_user(event) and semg_file.value != NO_RECORDING:
            intents.set(replay_file=semg_file.value)

    @play.on_click
    def _(_event) -> None:
        with intents.lock:
            intents.replay_playing = not intents.replay_playing

    @seek.on_update
    def _(event) -> None:
        if from_user(event):
            value = float(seek.value)
            if math.isfinite(value) and value >= 0:
                intents.request(ask.Seek(value))

    return SimpleNamespace(
        source=source, slider=slider, semg_file=semg_file, seek=seek, gauge=gauge, gauge_text=gauge_text
    )


def teach_panel(gui, intents: Intents) -> SimpleNamespace:
    """Record a take by dragging the hand, then save or discard it."""
    with gui.add_folder("Teach", expand_by_default=False):
        human = gui.add_checkbox(
            "Simulated human (tremor, jerks)", False, hint="Add a hand's tremor and involuntary jerks to your drag."
        )
        orientation = gui.add_checkbox(
            "Teach orientation (else locked)",
            False,
            hint="Locked: the tool keeps its orientation and the hand offers arrows only. Taught: rings turn the tool.",
        )
        record = gui.add_button(
            "Record", color="red", hint="Start a take at 100 Hz (the previous unsaved take is dropped)."
        )
        stop = gui.add_button("Stop", hint="Stop the take; save or discard it below.")
        take = gui.add_markdown("no take")
        name = gui.add_text(
            "Name", "", hint="The saved recording's name (its id is made from it); empty: 'demonstration'."
        )
        save = gui.add_button("Save", hint="Store the take as a recording; it is selected and optimized.")
        discard = gui.add_button("Discard", hint="Forget the take.")
        reset = gui.add_button("Hand back on the tool", hint="Put the dragged hand where the tool is now.")

    @human.on_update
    def _(event) -> None:
        if from_user(event):
            intents.set(simulated_human=bool(human.value))

    @orientation.on_update
    def _(event) -> None:
        if from_user(event):
            intents.set(teach_orientation=bool(orientation.value))

    @record.on_click
    def _(_event) -> None:
        intents.set(recording=True, mode="teach")

    @stop.on_click
    def _(_event) -> None:
        intents.set(recording=False)

    @save.on_click
    def _(_event) -> None:
        intents.request(ask.Save(name.value))

    @discard.on_click
    def _(_event) -> None:
        intents.request(ask.Discard())

    @reset.on_click
    def _(_event) -> None:
        intents.request(ask.ResetHand())

    return SimpleNamespace(take=take, name=name, orientation=orientation, record=record)


def bind_hand(hand, intents: Intents) -> None:
    """The gizmo's updates become the hand's target; non-finite or zero poses are refused and undone."""
    last = {"position": np.array(hand.position, float), "wxyz": np.array(hand.wxyz, float)}

    @hand.on_update
    async def _(_event) -> None:  # async: runs before viser shares the pose with the other tabs
        position, wxyz = np.asarray(hand.position, float), np.asarray(hand.wxyz, float)
        norm = float(np.linalg.norm(wxyz)) if np.all(np.isfinite(wxyz)) else 0.0
        if position.shape != (3,) or not np.all(np.isfinite(position)) or np.linalg.norm(position) > WORKSPACE_M:
            hand.position = last["position"]
            intents.request(
                ask.Refused(
                    f"hand position {position.tolist()} refused: it must be finite and within {WORKSPACE_M} m "
                    "of the base"
                )
            )
            return
        if wxyz.shape != (4,) or norm < 1e-6:
            hand.wxyz = last["wxyz"]
            intents.request(
                ask.Refused(f"hand orientation {wxyz.tolist()} refused: a quaternion must be finite and non-zero")
            )
            return
        last["position"], last["wxyz"] = position, wxyz / norm
        intents.set(target_position=position, target_wxyz=wxyz / norm)


def optimize_panel(gui, intents: Intents) -> SimpleNamespace:
    """The optimization parameters (defaults and bounds from OptimizationConfig).

    Dragging a slider re-optimizes while it moves (the loop keeps only the newest value); a typed
    value applies on Enter or Optimize. The loop checks every value and writes the message.
    """
    defaults = panel_values()
    with gui.add_form("Optimize") as form:
        fields = {}
        for p in PANEL_PARAMETERS:
            fields[p.name] = gui.add_slider(p.label, p.low, p.high, p.step, float(defaults[p.name]), hint=p.hint)
        lam_text = gui.add_markdown(lambda_text(panel_config_lambda(defaults)))
        constraint = gui.add_dropdown(
            "Constraint",
            [c.value for c in ConstraintType],
            initial_value=str(defaults["constraint"]),
            hint="cylinder: deviation across the path (paper's choice); ball: in any direction; box: per axis.",
        )
        message = gui.add_markdown(
            "Drag a slider: the spline follows. Type a value and press Enter, or click Optimize."
        )
        apply = gui.add_button("Optimize", hint="Optimize the selected recording with these values.")
        progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        cancel = gui.add_button(
            "Cancel", disabled=True, hint="Stop waiting for the optimization in flight; the shown spline stays."
        )
        summary = gui.add_markdown("")
    handles = SimpleNamespace(
        form=form,
        fields=fields,
        constraint=constraint,
        message=message,
        progress=progress,
        summary=summary,
        lam_text=lam_text,
        cancel=cancel,
    )

    def values() -> dict:
        out = {name: handle.value for name, handle in fields.items()}
        out["constraint"] = constraint.value
        return out

    def moved(event) -> None:
        if from_user(event):
            intents.request(ask.PanelValues(values()))

    for handle in (*fields.values(), constraint):
        handle.on_update(moved)

    form.on_submit(lambda _event: intents.request(ask.Optimize(values())))
    cancel.on_click(lambda _event: intents.request(ask.Cancel()))
    apply.on_click(lambda event: form.submit())
    return handles


def widen(handle, value: float) -> None:
    """Widen a slider's drawn range to hold a typed value, valid or refused: its box never clamps it on blur."""
    if value < handle.min:
        handle.min = value
    if value > handle.max:
        handle.max = value


def show_value(handle, value: float, parameter) -> None:
    """The loop puts a value in a slider: its drawn range is the declared hint, widened just to hold it."""
    value = float(value)
    low, high = min(parameter.low, value), max(parameter.high, value)
    if handle.min != low:
        handle.min = low
    if handle.max != high:
        handle.max = high
    if handle.value != value:
        handle.value = value


def number_text(value: float) -> str:
    """A parameter as both faces write it: 1e-05 as 1e-5, 0.005 as 0.005."""
    text = f"{value:.3g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def panel_config_lambda(values: dict) -> float:
    """lambda of the panel's values (its slider is log10 lambda)."""
    return next(p for p in PANEL_PARAMETERS if p.name == "lam").to_config(float(values["lam"]))


def lambda_text(lam: float) -> str:
    return f"lambda = {number_text(lam)} (the slider is log10 lambda)"


def show_panel(gui, on_toggle) -> dict:
    """One checkbox per drawn layer; ``on_toggle(Toggle(name, visible))`` is called from the callback."""
    layers = {  # checkbox label -> the layer's key in the views
        "robot": "robot",
        "task (waypoints, welding points)": "task",
        "demonstration": "demonstration",
        "tube": "tube",
        **{label: key for key, label, _ in SPLINES},
        "compare": "compare",
        "out of reach": "out of reach",
    }
    boxes = {}
    with gui.add_folder("Show", expand_by_default=False):
        for label, key in layers.items():
            boxes[key] = gui.add_checkbox(label, True, hint=f"Show or hide the {label}.")
    for key, box in boxes.items():
        box.on_update(lambda event, key=key, box=box: from_user(event) and on_toggle(ask.Toggle(key, bool(box.value))))
    return boxes


def legend_panel(gui) -> None:
    with gui.add_folder("Legend", expand_by_default=True):
        gui.add_html(legend_html())


def history_panel(gui, intents: Intents) -> SimpleNamespace:
    """Earlier optimizations of the selected recording: restore one, or overlay it in the scene."""
    with gui.add_folder("History", expand_by_default=False):
        choice = gui.add_dropdown(
            "Optimization", ["(none yet)"], hint="Earlier optimizations of this recording, newest first."
        )
        restore = gui.add_button("Restore", hint="Show this optimization and put its parameters in Optimize.")
        compare = gui.add_checkbox(
            "Overlay in the scene", False, hint="Draw this optimization's spline (cyan) next to the current one."
        )
        table = gui.add_markdown("")

    @restore.on_click
    def _(_event) -> None:
        intents.request(ask.Restore(choice.value))

    @compare.on_update
    def _(event) -> None:
        if from_user(event):
            intents.request(ask.Compare(choice.value if compare.value else None))

    @choice.on_update
    def _(event) -> None:
        if from_user(event) and compare.value:
            intents.request(ask.Compare(choice.value))

    return SimpleNamespace(choice=choice, compare=compare, table=table)


def plots_panel(gui) -> object:
    return gui.add_folder("Plots", expand_by_default=False)
