"""A live sEMG stream: LSL samples in, the paper's stiffness out, as they arrive.

:class:`LiveSemg` owns one LSL inlet and one thread that pulls chunks from it. Each chunk goes through
the same causal chain as a file (:class:`app.semg.EmgChain`: notch, high-pass, RMS, paper 000
Sec. IV-A) and eq. (1) with the current calibration, so the live stiffness of a stream equals the
offline stiffness of the same samples. Timestamps of a stream from another machine carry liblsl's
time correction (``proc_clocksync``); a stream from this machine is already stamped on its clock. So
they are on this machine's ``local_clock`` whatever machine the device streams from.

The raw samples and their timestamps are kept in a bounded ring for recordings. A stall or a
drop-out is recorded as a gap (a jump in ``t``, never invented samples); the stream is *stale* after
``stale_s`` without data and *lost* when its outlet vanishes, after which the inlet looks for it
every ``reconnect_every_s`` and carries on when it is back.
"""

from __future__ import annotations

import socket
import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from app.lsl.checks import check_stream, pick_channels
from app.lsl.config import LiveConfig
from app.lsl.discovery import StreamDescription, StreamSelector, resolve
from app.lsl.errors import StreamError, StreamFormatError, StreamLostError
from app.lsl.ring import SampleRing, SemgSegment
from app.lsl.scope import lsl
from app.lsl.screening import RateEstimate, screen_chunk
from app.lsl.status import Gap, LiveStatus
from app.semg import Calibration, EmgChain, EmgChainConfig
from app.semg import stiffness_at as resample_stiffness
from app.semg.calibration import stiffness as stiffness_eq1

__all__ = ["LiveSemg", "StiffnessListener"]

StiffnessListener = Callable[[np.ndarray, "np.ndarray | None", np.ndarray], None]
"""Called in the pull thread with t (k,) [s], sigma (k,) or None without calibration, envelope sum (k,)."""

_RING_BYTES = 256 * 2**20  # the raw history never takes more memory than this (10 min of 8 ch at 1 kHz: 48 MB)
_WARNING_S = 5.0  # a warning about samples (NaN dropped, slow irregular rate) stays in the status this long


class LiveSemg:
    """One connected live sEMG stream (see the module docstring).

    Args:
        selector: which stream (``StreamSelector.parse("type=EMG")``).
        calibration: the MVC calibration for eq. (1); None gives envelopes without stiffness until
            :meth:`set_calibration`.
        config: channel picking and timing.
        listeners: called like those of :meth:`add_listener`, from the very first chunk (one added
            after the constructor may miss the chunks that arrived meanwhile).

    Raises:
        StreamNotFoundError: nothing matches the selector.
        StreamFormatError: the stream cannot carry sEMG (see :func:`check_stream`) or does not fit the
            calibration.
    """

    def __init__(
        self,
        selector: StreamSelector,
        calibration: Calibration | None = None,
        config: LiveConfig | None = None,
        listeners: tuple[StiffnessListener, ...] = (),
    ) -> None:
        self.selector = selector
        self.config = config or LiveConfig()
        pylsl = lsl()
        self._pylsl = pylsl
        info, stream = resolve(selector, self.config.connect_wait_s)
        check_stream(stream, selector, self.config)
        self.stream = stream
        self._picks = pick_channels(stream, self.config, calibration)
        self._calibration = calibration
        self._lock = threading.Lock()
        self._arrived = threading.Condition(self._lock)
        self._listeners: list[StiffnessListener] = list(listeners)
        self._gaps: deque[Gap] = deque(maxlen=10_000)
        self._gap_count = 0
        self._samples = 0
        self._dropped = 0
        self._reconnects = 0
        self._message = ""  # the condition of the stream (lost, came back different)
        self._warning = ""  # the newest warning about its samples, shown for _WARNING_S
        self._warning_at = -np.inf
        self._state = "connected"
        self._t_last: float | None = None
        self._ready_t: float | None = None  # newest timestamp whose chunk every listener has seen
        self._sigma_last: float | None = None
        self._env_last: float | None = None
        self._arrival_last = pylsl.local_clock()
        self._time_correction: float | None = None
        self._rate_estimate = RateEstimate(stream.name, self.config.rate_estimate_s, self.config.min_rate_hz)
        self._rate: float | None = stream.rate_hz if stream.rate_hz > 0 else None
        self._chain: EmgChain | None = None
        self._ring: SampleRing | None = None
        if self._rate is not None:
            self._start_chain(self._rate)
        self._dead_inlets: list = []
        self._inlet = self._open(info, stream)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"lsl-inlet-{stream.name}", daemon=True)
        self._thread.start()

    # ----------------------------------------------------------------- public
    @property
    def channels(self) -> tuple[int, ...]:
        """The channel numbers used, 1-based."""
        return tuple(i + 1 for i in self._picks)

    @property
    def rate_hz(self) -> float | None:
        """The rate the chain runs at [Hz]; None while an irregular stream's rate is being measured."""
        return self._rate

    @property
    def calibration(self) -> Calibration | None:
        return self._calibration

    def set_calibration(self, calibration: Calibration | None) -> None:
        """Use another calibration from the next chunk on (its mains frequency restarts the chain)."""
        if calibration is not None and calibration.channels != len(self._picks):
            raise StreamFormatError(
                f"the calibration was made with {calibration.channels} channel(s) but {len(self._picks)} are used "
                f"from stream {self.stream.name!r}; calibrate with these channels or pick {calibration.channels}"
            )
        with self._lock:
            self._calibration = calibration
            if self._chain is not None and calibration is not None and calibration.mains_hz != self._mains():
                self._start_chain(self._rate)

    def add_listener(self, listener: StiffnessListener) -> None:
        """Call ``listener(t, sigma, envelope_sum)`` in the pull thread after every processed chunk."""
        with self._lock:
            self._listeners.append(listener)

    def remove_listener(self, listener: StiffnessListener) -> None:
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def status(self) -> LiveStatus:
        """The current state (stale is decided here, from the time since data last arrived)."""
        now = self._pylsl.local_clock()
        with self._lock:
            age = now - self._arrival_last
            state, message = self._state, self._message
            if state == "connected" and age > self.config.stale_s:
                state = "stale"
                message = message or f"no data from stream {self.stream.name!r} for {age:.1f} s"
            if now - self._warning_at < _WARNING_S:
                message = f"{message}; {self._warning}" if message else self._warning
            return LiveStatus(
                state=state,
                stream=self.stream,
                channels=self.channels,
                rate_hz=self._rate,
                samples=self._samples,
                dropped=self._dropped,
                gaps=self._gap_count,
                t_last=self._t_last,
                age_s=age,
                sigma=self._sigma_last,
                envelope_sum=self._env_last,
                calibrated=self._calibration is not None,
                reconnects=self._reconnects,
                time_correction_s=self._time_correction,
                message=message,
            )

    def current(self) -> tuple[float, float] | None:
        """The newest (t [s], sigma) with the current calibration; None before data or calibration."""
        with self._lock:
            if self._t_last is None or self._sigma_last is None:
                return None
            return self._t_last, self._sigma_last

    def gaps(self) -> list[Gap]:
        """The gaps recorded so far (the newest 10,000)."""
        with self._lock:
            return list(self._gaps)

    def segment(self, t_start: float, t_end: float) -> SemgSegment:
        """The raw samples with t_start <= t <= t_end (local LSL clock), as they arrived."""
        if self._ring is None:
            return SemgSegment(np.zeros(0), np.zeros((0, len(self._picks))), np.zeros(0))
        return self._ring.between(t_start, t_end)

    def span(self) -> tuple[float, float] | None:
        """Timestamps of the oldest and newest samples still held."""
        return None if self._ring is None else self._ring.span()

    def stiffness_at(self, t_query: np.ndarray) -> np.ndarray:
        """Stiffness at given times from the samples held, by linear interpolation (as a file replay).

        Args:
            t_query: Shape (m,), times on the local LSL clock [s], within the samples held.

        Raises:
            StreamError: no calibration yet.
            SignalError: the times reach outside the samples held.
        """
        calibration = self._calibration
        if calibration is None:
            raise StreamError("no calibration yet: calibrate (guided capture or a file) before asking for stiffness")
        t_query = np.asarray(t_query, dtype=float)
        seg = self.segment(float(t_query.min()) - 1.0, float(t_query.max()) + 1.0)
        sigma = np.clip(seg.envelope_sum / calibration.e_max, 0.0, 1.0)  # eq. (1)
        return resample_stiffness(seg.t, sigma, t_query)

    def wait_for(self, t: float, timeout: float) -> bool:
        """Block until a sample with timestamp >= t was processed (True) or ``timeout`` [s] passed (False).

        "Processed" means in the ring and handed to every listener.
        """
        with self._arrived:
            return self._arrived.wait_for(lambda: self._ready_t is not None and self._ready_t >= t, timeout)

    def close(self) -> None:
        """Stop pulling and release the inlet (idempotent)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=self.config.resolve_wait_s + 2.0)
        with self._lock:
            self._inlet = None
            self._dead_inlets.clear()
            self._state = "closed"

    def __enter__(self) -> LiveSemg:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------- private
    def _mains(self) -> float:
        return self._calibration.mains_hz if self._calibration is not None else self.config.mains_hz

    def _start_chain(self, rate: float) -> None:
        self._chain = EmgChain(EmgChainConfig(rate_hz=rate, mains_hz=self._mains()), len(self._picks))
        if self._ring is None:
            per_sample = 8 * (len(self._picks) + 2)  # raw channels, t and the envelope sum, float64
            capacity = min(int(self.config.buffer_s * rate), _RING_BYTES // per_sample)
            self._ring = SampleRing(max(1, capacity), len(self._picks))

    def _open(self, info, stream: StreamDescription):
        pylsl = self._pylsl
        # A stream from this machine is stamped on this very clock: liblsl's estimate of a zero offset
        # would only add noise (up to a millisecond on a loaded machine, enough to fake a gap).
        local = stream.hostname == socket.gethostname()
        flags = 0 if local else pylsl.proc_clocksync
        inlet = pylsl.StreamInlet(info, max_buflen=60, recover=False, processing_flags=flags)
        try:
            inlet.open_stream(timeout=2.0)
            self._time_correction = 0.0 if local else float(inlet.time_correction(timeout=2.0))
        except Exception as error:  # liblsl's TimeoutError / LostError: the outlet went away meanwhile
            raise StreamLostError(f"stream {self.stream.name!r} did not answer when connecting: {error}") from error
        return inlet

    def _run(self) -> None:
        lost_error = self._pylsl.util.LostError
        while not self._stop.is_set():
            inlet = self._inlet
            if inlet is None:
                self._reconnect()
                continue
            try:
                x, t = inlet.pull_chunk(timeout=0.05, max_samples=4096, min_samples=1, as_numpy=True)
            except lost_error:
                self._lost()
                continue
            if len(t):
                try:
                    self._ingest(np.asarray(x), np.asarray(t, dtype=float))
                except Exception as error:  # a bug must not kill the thread silently
                    with self._lock:
                        self._warning, self._warning_at = f"processing failed: {error}", self._pylsl.local_clock()

    def _lost(self) -> None:
        with self._lock:
            # The dead inlet is kept a while: destroying it at once races the teardown of an outlet
            # in this same process (liblsl then crashes); it goes at the next reconnection or close.
            self._dead_inlets.append(self._inlet)
            self._inlet = None
            self._state = "lost"
            last = f" after t = {self._t_last:.3f} s" if self._t_last is not None else ""
            self._message = f"stream {self.stream.name!r} vanished{last}; waiting for it to come back"

    def _reconnect(self) -> None:
        if self._stop.wait(self.config.reconnect_every_s):
            return
        s = self.stream
        same = StreamSelector(type=s.type, name=s.name, source_id=s.source_id or None)
        try:
            info, stream = resolve(same, self.config.resolve_wait_s, uid=s.uid)
        except StreamError:
            return
        if (stream.channels, stream.rate_hz, stream.channel_format) != (s.channels, s.rate_hz, s.channel_format):
            with self._lock:
                self._message = (
                    f"stream {s.name!r} came back as {stream.label()} where it was {s.label()}; "
                    "disconnect and connect again to use it"
                )
            return
        try:
            inlet = self._open(info, stream)
        except StreamLostError:
            return
        with self._lock:
            self.stream = stream
            self._inlet = inlet
            self._dead_inlets.clear()
            self._state = "connected"
            self._message = ""
            self._reconnects += 1
            self._arrival_last = self._pylsl.local_clock()

    def _ingest(self, x: np.ndarray, t: np.ndarray) -> None:
        last = self._t_last if self._t_last is not None else -np.inf
        screened = screen_chunk(x, t, last, self._picks, self.stream.name)
        x, t, notes = screened.x, screened.t, list(screened.notes)
        self._dropped += screened.dropped
        if self._rate is None:
            x, t = self._measure_rate(x, t)
        if len(t) == 0:
            if notes:
                with self._lock:
                    self._warning, self._warning_at = notes[-1], self._pylsl.local_clock()
            return
        arrival = self._pylsl.local_clock()
        with self._lock:
            steps = np.diff(np.r_[last if np.isfinite(last) else t[0], t])
            for k in np.flatnonzero(steps > self.config.gap_factor / self._rate):
                before = float(t[k - 1]) if k > 0 else float(last)
                self._gaps.append(Gap(before, float(t[k]), max(1, int(round(steps[k] * self._rate)) - 1)))
                self._gap_count += 1
            env = self._chain.process(x)  # the chunked chain of app.semg (chunked == whole)
            env_sum = np.sum(env, axis=1)
            calibration = self._calibration
            sigma = None if calibration is None else stiffness_eq1(env, calibration.e_max)  # eq. (1)
            self._ring.append(t, x, env_sum)
            self._samples += len(t)
            self._t_last = float(t[-1])
            self._env_last = float(env_sum[-1])
            self._sigma_last = None if sigma is None else float(sigma[-1])
            self._arrival_last = arrival
            if notes:
                self._warning, self._warning_at = notes[-1], arrival
            listeners = list(self._listeners)
        try:
            for listener in listeners:
                listener(t, sigma, env_sum)
        finally:
            with self._arrived:  # waiters see the chunk after every listener had it
                self._ready_t = self._t_last
                self._arrived.notify_all()

    def _measure_rate(self, x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Irregular streams: hold samples until their timestamps span ``rate_estimate_s``, then fix the rate."""
        x, t, rate, warning = self._rate_estimate.add(x, t)
        if warning is not None:
            with self._lock:
                self._warning, self._warning_at = warning, self._pylsl.local_clock()
        if rate is not None:
            with self._lock:
                self._rate = rate
                self._start_chain(rate)
        return x, t
