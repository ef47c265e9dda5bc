"""The studio's one live stream: connect, disconnect, publish its stiffness, calibrate from it.

One :class:`LiveLink` belongs to the studio; the HTTP API, the GUI and the command line all go
through it, so they see the same connection. It holds no web or GUI code: callers poll
:meth:`status` and :meth:`capture_status`, or read :meth:`stiffness` in their own loop.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Sequence

from app.errors import BusyError, InvalidParameterError
from app.lsl.capture import CaptureProtocol, MvcCapture
from app.lsl.config import LiveConfig
from app.lsl.discovery import StreamDescription, StreamSelector, discover
from app.lsl.errors import StreamError, StreamFormatError
from app.lsl.inlet import LiveSemg
from app.lsl.outlet import StiffnessOutlet
from app.lsl.recording import take_semg
from app.lsl.ring import SemgSegment
from app.lsl.scope import lsl
from app.semg import Calibration, CalibrationResult

__all__ = ["MAX_DISCOVERIES", "LiveLink"]

MAX_DISCOVERIES = 2  # stream discoveries listening at once (each holds a worker thread while it listens)


class LiveLink:
    """Owner of the connected stream (at most one), its stiffness outlet and the guided capture.

    Args:
        on_calibration: called with the result of a finished guided capture (the studio makes it
            the current calibration).
        current_calibration: returns the calibration a new connection starts with (the studio's).
        publish: publish the live stiffness as an LSL ``Stiffness`` stream while connected.
        config: defaults for connections (channel picks given to :meth:`connect` override them).
    """

    def __init__(
        self,
        on_calibration: Callable[[CalibrationResult], None] | None = None,
        publish: bool = True,
        config: LiveConfig | None = None,
        current_calibration: Callable[[], Calibration | None] | None = None,
    ) -> None:
        self.on_calibration = on_calibration
        self.current_calibration = current_calibration
        self.publish = publish
        self.config = config or LiveConfig()
        self._lock = threading.RLock()
        self._live: LiveSemg | None = None
        self._outlet: StiffnessOutlet | None = None
        self._capture: MvcCapture | None = None
        self._capture_thread: threading.Thread | None = None
        self._capture_state = {"state": "idle"}
        self._calibration_note = ""  # why the connected stream has no calibration, if it should have one
        self._discoveries = threading.BoundedSemaphore(MAX_DISCOVERIES)
        self._connecting = threading.Lock()

    # ------------------------------------------------------------------ streams
    def streams(self, selector: StreamSelector | None = None, wait_s: float = 1.0) -> list[StreamDescription]:
        """The streams on the discovery scope, optionally only those a selector matches.

        At most MAX_DISCOVERIES run at once (each holds a worker thread for ``wait_s``).

        Raises:
            BusyError: MAX_DISCOVERIES discoveries run already (try again after ``retry_after_s``).
        """
        if not self._discoveries.acquire(blocking=False):
            raise BusyError(
                f"{MAX_DISCOVERIES} stream discoveries are already listening; try again in a moment", max(wait_s, 1.0)
            )
        try:
            return discover(selector, wait_s)
        finally:
            self._discoveries.release()

    @property
    def live(self) -> LiveSemg | None:
        """The connected stream, None when disconnected."""
        return self._live

    def connect(
        self,
        selector: StreamSelector,
        channels: Sequence[int] | None = None,
        calibration: Calibration | None = None,
    ) -> dict:
        """Connect a stream (replacing the connected one); returns :meth:`status`.

        Args:
            selector: which stream.
            channels: channel numbers to use (1-based); all when None.
            calibration: the calibration for eq. (1); None takes ``current_calibration()`` (when
                there is none either, the stream gives envelopes without stiffness).

        Raises:
            StreamNotFoundError, StreamFormatError: see :class:`LiveSemg`.
        """
        config = self.config
        if channels is not None:
            config = dataclasses.replace(config, channels=tuple(channels))
        if calibration is None and self.current_calibration is not None:
            calibration = self.current_calibration()
        with self._connecting:  # one connection at a time, so there is never more than one outlet
            with self._lock:
                created = self.publish and self._outlet is None
                if created:
                    self._outlet = StiffnessOutlet()
                outlet = self._outlet if self.publish else None
            # The outlet listens from the first chunk on; the connection raises before the old one is
            # dropped, and a first connection that fails publishes nothing: its outlet is withdrawn at once.
            try:
                live = LiveSemg(selector, calibration, config, (outlet,) if outlet is not None else ())
            except BaseException:
                if created:
                    with self._lock:
                        self._outlet = None
                    outlet.close()
                raise
            self._calibration_note = ""
            with self._lock:
                if self._live is not None and outlet is not None:
                    self._live.remove_listener(outlet)  # the old stream stops feeding it at once
                self._close_locked()
                self._live = live
        return self.status()

    def disconnect(self) -> bool:
        """Close the connected stream; False when there was none."""
        with self._lock:
            was = self._live is not None
            self._close_locked()
            return was

    def _close_locked(self) -> None:
        if self._capture is not None:
            self._capture.cancel()
        if self._live is not None:
            self._live.close()
            self._live = None

    def close(self) -> None:
        """Disconnect and stop publishing (at shutdown)."""
        with self._lock:
            self._close_locked()
            outlet, self._outlet = self._outlet, None
        if outlet is not None:
            outlet.close()

    def status(self) -> dict:
        """``{"connected": False}``, or the stream's :class:`LiveStatus` as a dict with ``connected``."""
        live = self._live
        if live is None:
            return {"connected": False}
        body = {"connected": True, **live.status().to_dict()}
        if self._calibration_note:
            body["message"] = "; ".join(m for m in (body["message"], self._calibration_note) if m)
        return body

    def set_calibration(self, calibration: Calibration | None) -> None:
        """Use a new calibration for the live stiffness (no-op while disconnected).

        A calibration made with another channel count than the stream's leaves the stream without
        one (no stiffness), and :meth:`status` says why, rather than refusing the calibration.
        """
        live = self._live
        if live is None:
            return
        try:
            live.set_calibration(calibration)
            self._calibration_note = ""
        except StreamFormatError as error:
            live.set_calibration(None)
            self._calibration_note = str(error)

    def stiffness(self) -> float | None:
        """The newest live stiffness sigma, or None when disconnected, stale, lost or uncalibrated."""
        live = self._live
        if live is None:
            return None
        status = live.status()
        return None if status.stale or status.sigma is None else status.sigma

    def clock(self) -> float:
        """Now on the LSL clock (``local_clock``) [s]: the clock of live samples, for stamping a take."""
        return lsl().local_clock()

    def take_semg(self, t_first: float, t_last: float) -> SemgSegment:
        """The raw sEMG of a take (with its pre-roll), see :func:`app.lsl.recording.take_semg`."""
        live = self._require()
        return take_semg(live, t_first, t_last)

    def _require(self) -> LiveSemg:
        live = self._live
        if live is None:
            raise StreamError("no stream is connected: connect one first (POST /api/stream, or Stiffness > Live)")
        return live

    # ------------------------------------------------------------------ capture
    def start_capture(self, protocol: CaptureProtocol | None = None) -> dict:
        """Start the guided MVC capture in a thread; returns :meth:`capture_status`."""
        live = self._require()
        with self._lock:
            if self._capture_thread is not None and self._capture_thread.is_alive():
                raise InvalidParameterError("a calibration capture is already running; wait for it or cancel it")
            capture = MvcCapture(live, protocol)
            self._capture = capture
            self._capture_state = {"state": "running"}
            self._capture_thread = threading.Thread(target=self._run_capture, args=(capture,), daemon=True)
            self._capture_thread.start()
        return self.capture_status()

    def _run_capture(self, capture: MvcCapture) -> None:
        try:
            result = capture.run()
        except Exception as error:  # shown to the user; a bug shows too rather than dying silently
            with self._lock:
                self._capture_state = {"state": "failed", "error": str(error)}
            return
        if self.on_calibration is not None:
            self.on_calibration(result)
        self.set_calibration(result.calibration)
        with self._lock:
            self._capture_state = {
                "state": "done",
                "calibration": result.calibration.to_dict(),
                "warnings": list(result.warnings),
            }

    def cancel_capture(self) -> None:
        with self._lock:
            if self._capture is not None:
                self._capture.cancel()

    def capture_status(self) -> dict:
        """``state`` (idle, running, done, failed), the current ``prompt``, and the result or ``error``."""
        with self._lock:
            body = dict(self._capture_state)
            capture = self._capture
        if capture is not None and capture.prompt is not None:
            body["prompt"] = capture.prompt.to_dict()
        return body
