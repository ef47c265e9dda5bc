"""Stiffness > Live: pick an LSL stream, connect it, watch its stiffness, calibrate from it.

``build_live_panel`` builds the widgets inside the caller's folder and binds the buttons to the
studio's live link (``studio.live``, one owner of the connection). A button's callback only hands
the action (with the widget values it needs) to ``run``: the studio's GUI records it as an intent
and its loop runs it in a worker, so a Connect that waits for a stream never blocks a viser thread.
Widgets are only written by ``LivePanel.refresh``, which the GUI's fixed-rate loop calls every tick
(it redraws at most ``refresh_hz`` times a second), so the panel never races the loop.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

from app.errors import TeachingError
from app.lsl import StreamDescription, StreamSelector, parse_channels

__all__ = ["LivePanel", "build_live_panel"]

_NONE = "(no stream found: press Refresh)"
_STATE_MARK = {"connected": "🟢 live", "stale": "🟠 stale", "lost": "🔴 lost", "closed": "⚪ closed"}


@dataclass
class LivePanel:
    """The live panel's handles, and the one method the GUI loop calls."""

    gui_api: object
    studio: object
    stream_dropdown: object
    channels: object
    connect_button: object
    disconnect_button: object
    refresh_button: object
    calibrate_button: object
    state_text: object
    prompt_text: object
    gauge: object
    refresh_hz: float = 10.0
    _streams: dict[str, StreamDescription] = field(default_factory=dict)
    _note: str = ""
    _options: list[str] | None = None
    _last_draw: float = 0.0
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def stiffness(self) -> float | None:
        """The live stiffness for teaching, None when it should not be used (no stream, stale)."""
        return self.studio.live.stiffness()

    def list_streams(self) -> None:
        """Discover streams (EMG first) and offer them in the dropdown."""
        try:
            found = self.studio.live.streams(wait_s=0.5)
        except TeachingError as error:
            self._say(str(error))
            return
        found.sort(key=lambda d: (d.type.lower() != "emg", d.name))
        with self._lock:
            self._streams = {d.label(): d for d in found}
            self._options = list(self._streams) or [_NONE]  # drawn by refresh()
        self._say(f"{len(found)} stream(s) on this machine" if found else "no LSL stream on this machine")

    def connect(self, label: str | None = None, channels: str | None = None) -> None:
        """Connect the stream of this dropdown label with these channels (default: the widgets' values)."""
        label = self.stream_dropdown.value if label is None else label
        channels = self.channels.value if channels is None else channels
        with self._lock:
            stream = self._streams.get(label)
        if stream is None:
            self._say("choose a stream first (Refresh lists them)")
            return
        selector = StreamSelector(type=stream.type, name=stream.name, source_id=stream.source_id or None)
        try:
            self.studio.live.connect(selector, parse_channels(channels))  # with the studio's current calibration
            self._say(f"connected to {stream.label()}")
        except TeachingError as error:
            self._say(str(error))

    def disconnect(self) -> None:
        self._say("disconnected" if self.studio.live.disconnect() else "no stream was connected")

    def calibrate(self) -> None:
        try:
            self.studio.live.start_capture()
            self._say("guided calibration: follow the prompts")
        except TeachingError as error:
            self._say(str(error))

    def _say(self, text: str) -> None:
        with self._lock:
            self._note = text

    def refresh(self, now: float | None = None) -> None:
        """Redraw from the studio's state (call it from the GUI loop; cheap when not due)."""
        now = time.perf_counter() if now is None else now
        if now - self._last_draw < 1.0 / self.refresh_hz:
            return
        self._last_draw = now
        status = self.studio.live.status()
        with self._lock:
            note, options, self._options = self._note, self._options, None
        if options is not None:
            self.stream_dropdown.options = options
        if not status["connected"]:
            _show(self.state_text, f"**Not connected.** {note}")
            _gauge(self.gauge, 0.0)
            _show(self.prompt_text, "")
            return
        mark = _STATE_MARK.get(status["state"], status["state"])
        stream = status["stream"]
        rate = f"{status['rate_hz']:g} Hz" if status["rate_hz"] else "measuring rate"
        lines = [
            f"**{mark}** {stream['name']} ({stream['type']}), channels {status['channels'][0]}-{status['channels'][-1]}"
            f" of {stream['channels']}, {rate}",
            f"{status['samples']} samples, {status['gaps']} gap(s), {status['dropped']} dropped",
        ]
        if not status["calibrated"]:
            lines.append("No calibration: calibrate (guided) or upload an MVC recording.")
        if status["message"] or note:
            lines.append(status["message"] or note)
        _show(self.state_text, "  \n".join(lines))
        sigma = status["sigma"]
        _gauge(self.gauge, 0.0 if sigma is None or status["stale"] else 100.0 * sigma)
        capture = self.studio.live.capture_status()
        prompt = capture.get("prompt")
        if capture["state"] in ("done", "failed") and note.startswith("guided calibration"):
            self._say("calibrated from the stream" if capture["state"] == "done" else "the guided calibration failed")
        if capture["state"] == "running" and prompt is not None:
            progress = 100.0 * prompt["elapsed_s"] / prompt["total_s"]
            _show(self.prompt_text, f"### {prompt['message']}\n{progress:.0f}% of the capture")
        elif capture["state"] == "done":
            e_max = capture["calibration"]["e_max"]
            warnings = " ".join(capture.get("warnings", []))
            _show(self.prompt_text, f"Calibrated: e_max = {e_max:.4g}. {warnings}")
        elif capture["state"] == "failed":
            _show(self.prompt_text, f"Calibration failed: {capture['error']}")
        else:
            _show(self.prompt_text, "")


def _show(handle, content: str) -> None:
    """Write a markdown widget only when its text changes (every write is a message to every tab)."""
    if handle.content != content:
        handle.content = content


def _gauge(handle, value: float) -> None:
    if handle.value != value:
        handle.value = value


def build_live_panel(
    gui_api, studio, refresh_hz: float = 10.0, run: Callable[[str, Callable[[], None]], None] | None = None
) -> LivePanel:
    """Build the Live panel in the current GUI container (e.g. inside ``gui.add_folder("Live")``).

    Args:
        gui_api: ``server.gui`` (shared by every browser tab) or a client's ``client.gui``.
        studio: the studio; the panel uses ``studio.live`` (a :class:`app.lsl.LiveLink`).
        refresh_hz: how often :meth:`LivePanel.refresh` redraws.
        run: called from a button's callback with the action's name and a function to run later, off
            viser's threads (the studio's GUI queues it for a worker); default: run it at once.

    Returns:
        The panel; call ``panel.refresh()`` from the GUI loop and use ``panel.stiffness()`` as the
        teaching stiffness when the live source is chosen.
    """
    gui = gui_api
    gui.add_markdown("Live sEMG from an LSL stream on this machine (an armband's LSL app, or `semg-stream`).")
    dropdown = gui.add_dropdown("Stream", [_NONE])
    refresh_button = gui.add_button("Refresh")
    channels = gui.add_text("Channels", "all", hint="channel numbers from 1, e.g. 1-8 or 1,3,5 (all: every channel)")
    connect_button = gui.add_button("Connect", color="green")
    disconnect_button = gui.add_button("Disconnect")
    state_text = gui.add_markdown("**Not connected.**")
    gauge = gui.add_progress_bar(0.0, color="red")
    calibrate_button = gui.add_button("Calibrate (guided)", hint="three maximum contractions, with a countdown")
    prompt_text = gui.add_markdown("")
    panel = LivePanel(
        gui_api,
        studio,
        dropdown,
        channels,
        connect_button,
        disconnect_button,
        refresh_button,
        calibrate_button,
        state_text,
        prompt_text,
        gauge,
        refresh_hz,
    )
    run = run or (lambda _name, action: action())
    # viser runs these in its thread pool: they hand the action (and the values it needs) to run
    refresh_button.on_click(lambda _event: run("refresh", panel.list_streams))
    connect_button.on_click(lambda _event: run("connect", partial(panel.connect, dropdown.value, channels.value)))
    disconnect_button.on_click(lambda _event: run("disconnect", panel.disconnect))
    calibrate_button.on_click(lambda _event: run("calibrate", panel.calibrate))
    return panel
