"""The panels of using a result: run it on the simulated Panda, guide along it, export it.

Like :mod:`app.gui.panels`: each function builds one folder's widgets, and their callbacks only
record typed requests (:mod:`app.gui.requests`) for the loop.
"""

from __future__ import annotations

from types import SimpleNamespace

from app.errors import InvalidParameterError
from app.gui import requests as ask
from app.gui.guidance import GUIDE_LAWS
from app.gui.panels import from_user
from app.gui.state import Intents
from app.splines import RATE

__all__ = ["EXPORT_FORMATS", "checked_rate", "execute_panel", "export_panel", "guide_panel"]

# Export formats offered in the panel: label -> the suffix the Studio exports (a new format is one line).
EXPORT_FORMATS = {"trajectory CSV": "csv", "trajectory MCAP (ROS 2)": "mcap", "report JSON": "json"}


def execute_panel(gui, intents: Intents) -> SimpleNamespace:
    """Run the demonstration or the optimized trajectory on the simulated Panda; figures side by side."""
    with gui.add_folder("Execute", expand_by_default=False):
        gui.add_markdown(
            "Plays the path on the simulated Panda (joint PD control). **PAV** = peak absolute value over the run, "
            "per joint: tracking error [mrad] and torque [N m]. "
            "Joints **J1-J7** count from the base (J1) to the flange (J7)."
        )
        raw = gui.add_button("Run demonstration", hint="The raw demonstration, as recorded.")
        optimized = gui.add_button("Run optimized", hint="The constrained spline of the current optimization.")
        figures = gui.add_markdown("")

    raw.on_click(lambda _event: intents.request(ask.Execute("raw")))
    optimized.on_click(lambda _event: intents.request(ask.Execute("optimized")))
    return SimpleNamespace(figures=figures)


def guide_panel(gui, intents: Intents) -> SimpleNamespace:
    """Guidance along the optimized path, with its phase law shown and switchable while guiding."""
    with gui.add_folder("Guide", expand_by_default=False):
        law = gui.add_dropdown(
            "Phase law",
            list(GUIDE_LAWS),
            initial_value="lqt",
            hint="; ".join(f"{k}: {v}" for k, v in GUIDE_LAWS.items()) + ". Can be changed while guiding.",
        )
        start = gui.add_button("Start guidance", hint="The hand now drags the tool along the optimized path.")
        stop = gui.add_button("Back to teaching", hint="Leave guidance; its markers are removed.")
        text = gui.add_markdown(
            "Not guiding. Drag the hand after Start: the reference (green ball) follows along the path."
        )
        phase_folder = gui.add_folder("Phase", expand_by_default=True)

    @law.on_update
    def _(event) -> None:
        if from_user(event) and law.value in GUIDE_LAWS:
            intents.set(guide_method=law.value)

    @start.on_click
    def _(_event) -> None:
        intents.set(mode="guide", guide_method=law.value, recording=False)

    @stop.on_click
    def _(_event) -> None:
        intents.set(mode="teach")

    return SimpleNamespace(law=law, text=text, phase_folder=phase_folder)


def export_panel(gui, intents: Intents) -> SimpleNamespace:
    """Download the current optimization: format and rate chosen here, the download starts at once."""
    with gui.add_folder("Export", expand_by_default=False):
        fmt = gui.add_dropdown("Format", list(EXPORT_FORMATS), hint="What to download.")
        rate = gui.add_number(
            "Rate [Hz] (0 = as recorded)",
            0,
            min=0,
            max=RATE.high,
            step=1,
            hint=f"Sample the trajectory at this rate, {RATE.range_text()}; 0 keeps the demonstration's own times.",
        )
        download = gui.add_button("Download", hint="The file name carries the settings it was computed with.")
        message = gui.add_markdown("")

    @download.on_click
    def _(event) -> None:
        intents.request(ask.Download(EXPORT_FORMATS[fmt.value], rate.value, event.client))

    return SimpleNamespace(format=fmt, rate=rate, message=message)


def checked_rate(value) -> float | None:
    """The export rate of the panel's field: None for 0 (the demonstration's own times), else a valid rate.

    Raises:
        InvalidParameterError: the rate is not 0 and outside RATE, with the valid range.
    """
    if value == 0:
        return None
    try:
        RATE.check(value)
    except InvalidParameterError as error:
        raise InvalidParameterError(f"{error} (or 0 for the demonstration's own times)") from None
    return float(value)
