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
from app.parameters import parse_number, specs
from app.robot import TIME_LAWS, ExportConfig
from app.splines import RATE

__all__ = [
    "EXPORT_FORMATS",
    "checked_rate",
    "checked_speed",
    "execute_panel",
    "export_panel",
    "guide_panel",
    "limits_html",
]

# Export formats offered in the panel: label -> the suffix the Studio exports (a new format is one line).
EXPORT_FORMATS = {"trajectory CSV": "csv", "trajectory MCAP (ROS 2)": "mcap", "report JSON": "json"}
SPEED = next(s for s in specs(ExportConfig) if s.name == "speed")
_DEFAULT_LAW = next(s for s in specs(ExportConfig) if s.name == "time_law").default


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
        on_robot = gui.add_checkbox(
            "Run on robot",
            initial_value=False,
            hint="Through libfranka (franky) on the Franka or franka-sim at the host below "
            "(`python -m app robot-sim` starts one here); the optimized run is its scaled export.",
        )
        host = gui.add_text("Robot host", initial_value="127.0.0.1", hint="the robot's address (FCI on)")
        figures = gui.add_markdown("")

    def run(which: str) -> None:
        intents.request(ask.Execute(which, host.value.strip() if on_robot.value else None))

    raw.on_click(lambda _event: run("raw"))
    optimized.on_click(lambda _event: run("optimized"))
    return SimpleNamespace(figures=figures, on_robot=on_robot, host=host)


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
    """Download the current optimization: format, time law, speed and rate chosen here.

    The fields are text, never clamped: the loop checks them with the page's messages. A download
    over the Panda's limits asks first: *Download anyway* or *Use the scaled law*.
    """
    with gui.add_folder("Export", expand_by_default=False):
        fmt = gui.add_dropdown("Format", list(EXPORT_FORMATS), hint="What to download.")
        law = gui.add_dropdown(
            "Time law",
            list(TIME_LAWS),
            initial_value=str(_DEFAULT_LAW),
            hint="demonstration: its own times; scaled: slowed into the Panda's limits; time-optimal: as fast as "
            "the limits allow; constant-speed: the tool at the speed below.",
        )
        speed = gui.add_text(
            "Speed [m/s]", "", hint=f"constant-speed only: {SPEED.range_text()}; empty: {SPEED.default:g}."
        )
        rate = gui.add_text(
            "Rate [Hz]",
            "",
            hint=f"Sample the trajectory at this rate, {RATE.range_text()}; 0 or empty: the timing's own samples.",
        )
        download = gui.add_button("Download", hint="The file name carries the settings it was computed with.")
        limits = gui.add_html("")
        anyway = gui.add_button("Download anyway", visible=False, color="red", hint="Over the Panda's limits.")
        scaled = gui.add_button("Use the scaled law", visible=False, hint="Slowed until every limit holds.")
        message = gui.add_markdown("")

    @download.on_click
    def _(event) -> None:
        intents.request(ask.Download(EXPORT_FORMATS[fmt.value], rate.value, event.client, law.value, speed.value))

    @anyway.on_click
    def _(event) -> None:
        intents.request(ask.Download(EXPORT_FORMATS[fmt.value], rate.value, event.client, law.value, speed.value, True))

    @scaled.on_click
    def _(event) -> None:
        intents.request(ask.Download(EXPORT_FORMATS[fmt.value], rate.value, event.client, "scaled", "", True))

    return SimpleNamespace(
        format=fmt, law=law, speed=speed, rate=rate, message=message, limits=limits, anyway=anyway, scaled=scaled
    )


def checked_speed(text) -> float | None:
    """The constant-speed law's speed of the panel's field (None for empty: the default)."""
    if text is None or str(text).strip() == "":
        return None
    SPEED.check(text)  # strict, as the command line and HTTP read it ("1_0" and " 1 " are not numbers there either)
    return parse_number(text)


def limits_html(report: dict) -> str:
    """The limit ratios of an export's report, red above 1, with the limiting quantity and joint."""
    rows = []
    for key, value in (report.get("limit_ratios") or {}).items():
        if value is None:
            continue
        style = ' style="color:#c62828;font-weight:bold"' if value > 1 else ""
        rows.append(f"<tr{style}><td>{key.replace('_', ' ')}</td><td>{value:.2f}x</td></tr>")
    limiting = report.get("limiting")
    if limiting:
        joint = f" of joint {limiting['joint']}" if limiting.get("joint") else ""
        colour = "#c62828" if limiting["ratio"] > 1 else "inherit"
        head = (
            f'<b style="color:{colour}">{limiting["quantity"].replace("_", " ")}{joint}: '
            f"{limiting['ratio']:.2f}x its limit</b>"
        )
    else:
        head = "<b>no joints (out of the Panda's reach)</b>"
    law = f"{report.get('time_law')}, {report.get('duration_s', 0):.1f} s"
    return f'<div style="font-size:0.8em">{law}: {head}<table>{"".join(rows)}</table></div>'


def checked_rate(value) -> float | None:
    """The export rate of the panel's field: None for 0 or empty (the timing's own samples), else a valid rate.

    Raises:
        InvalidParameterError: the rate is not 0 and outside RATE, with the valid range.
    """
    if isinstance(value, str):
        if value.strip() == "":
            return None
        try:
            value = float(value)
        except ValueError:
            raise InvalidParameterError(
                f"rate must be a number in {RATE.range_text()}, got {value[:20]!r} "
                "(or 0 for the demonstration's own times)"
            ) from None
    if value == 0:
        return None
    try:
        RATE.check(value)
    except InvalidParameterError as error:
        raise InvalidParameterError(f"{error} (or 0 for the demonstration's own times)") from None
    return float(value)
