"""LSL outlets of the studio: the live stiffness, and an sEMG file played as if from an armband.

:class:`StiffnessOutlet` publishes sigma (eq. 1) as a stream of type ``Stiffness``, 1 channel at
100 Hz, for external haptics (the vibrotactile bracelet of paper 000) or loggers. Its samples carry
the timestamps of the sEMG samples they come from, on the local LSL clock.

:func:`stream_file` streams an sEMG recording in real time, so that the live mode can be tried
without hardware.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from app.demonstration import DEMONSTRATION_RATE_HZ
from app.errors import InvalidParameterError, SignalError
from app.lsl.config import MIN_RATE_HZ
from app.lsl.scope import lsl
from app.parameters import ParameterSpec

__all__ = [
    "MAX_STREAM_RATE_HZ",
    "STIFFNESS_RATE_HZ",
    "STREAM_RATE",
    "StiffnessOutlet",
    "check_stream_rate",
    "destroy_outlet",
    "semg_outlet",
    "stream_file",
]

STIFFNESS_RATE_HZ = DEMONSTRATION_RATE_HZ  # the live stiffness is streamed at the demonstration rate
MAX_STREAM_RATE_HZ = 20_000.0  # twice the fastest sEMG amplifiers' 10 kHz; more is a typing mistake
STREAM_RATE = ParameterSpec(
    name="rate", default=None, help="stream at this rate instead of the file's", unit="Hz", low=MIN_RATE_HZ,
    high=MAX_STREAM_RATE_HZ,
)  # fmt: skip
"""The rate an sEMG file is streamed at: as a live stream must have, at least the sEMG chain's 500 Hz."""


def check_stream_rate(file_rate_hz: float, rate_hz: float | None = None, where: str = "the sEMG recording") -> float:
    """The rate to stream a recording at (``rate_hz``, else its own), or a message saying what is valid.

    Args:
        file_rate_hz: the recording's own rate [Hz].
        rate_hz: the rate asked for [Hz], or None for the recording's own.
        where: how messages name the recording.

    Raises:
        SignalError: the recording is sampled below MIN_RATE_HZ (no live inlet would take it), or, without
            ``rate_hz``, above MAX_STREAM_RATE_HZ.
        InvalidParameterError: ``rate_hz`` is outside STREAM_RATE's range.
    """
    if not file_rate_hz >= MIN_RATE_HZ:
        raise SignalError(
            f"{where} is sampled at {file_rate_hz:g} Hz, below the {MIN_RATE_HZ:g} Hz the sEMG chain needs (a live "
            f"stream below {MIN_RATE_HZ:g} Hz is refused); stream a recording made at >= {MIN_RATE_HZ:g} Hz "
            "(1000 Hz is usual)"
        )
    if rate_hz is not None:
        STREAM_RATE.check(rate_hz)
        return float(rate_hz)
    if file_rate_hz > MAX_STREAM_RATE_HZ:
        raise SignalError(
            f"{where} is sampled at {file_rate_hz:g} Hz, above the {MAX_STREAM_RATE_HZ:g} Hz it can be streamed at; "
            f"stream it at a rate {STREAM_RATE.range_text()} (--rate HZ; it then plays slower)"
        )
    return float(file_rate_hz)


class StiffnessOutlet:
    """The live stiffness as an LSL stream (type ``Stiffness``, 1 channel ``sigma``, 100 Hz, double).

    Feed it every processed chunk (it is a :data:`app.lsl.inlet.StiffnessListener`); it pushes the
    stiffness on a 10 ms grid of the sEMG timestamps, holding the newest sample (causal). Across a
    gap of the sEMG stream it pushes nothing: a gap stays a gap.

    Args:
        name: the stream's name.
        source_id: its source id (stable, so receivers can recover it after a restart).
    """

    def __init__(self, name: str = "TeachingStudioStiffness", source_id: str = "teaching-studio-stiffness") -> None:
        pylsl = lsl()
        info = pylsl.StreamInfo(name, "Stiffness", 1, STIFFNESS_RATE_HZ, pylsl.cf_double64, source_id)
        info.set_channel_labels(["sigma"])
        info.set_channel_units(["normalized"])
        self._outlet = pylsl.StreamOutlet(info)
        self._next: float | None = None  # the next grid time to publish [s]
        self._held: float | None = None  # the newest sigma before the next grid time
        self._lock = threading.Lock()
        self.name = name

    def __call__(self, t: np.ndarray, sigma: np.ndarray | None, envelope_sum: np.ndarray) -> None:
        self.feed(t, sigma)

    @property
    def closed(self) -> bool:
        return self._outlet is None

    def close(self) -> None:
        """Withdraw the stream now (its sockets close; receivers see it vanish), not when the garbage
        collector finds the object; feeding it afterwards publishes nothing."""
        with self._lock:
            outlet, self._outlet = self._outlet, None
        if outlet is not None:
            destroy_outlet(outlet)

    def feed(self, t: np.ndarray, sigma: np.ndarray | None) -> int:
        """Publish the grid points up to the newest sample of a chunk; returns how many were pushed.

        Args:
            t: Shape (k,), sEMG timestamps on the local LSL clock [s], increasing.
            sigma: Shape (k,), stiffness at those samples; None (no calibration) publishes nothing.
        """
        if sigma is None or len(t) == 0:
            return 0
        step = 1.0 / STIFFNESS_RATE_HZ
        with self._lock:
            if self._outlet is None:  # closed
                return 0
            if self._next is None or t[0] > self._next + step:  # first chunk, or after a gap
                self._next = float(np.ceil(t[0] / step) * step)
                self._held = None
            if t[-1] < self._next:
                self._held = float(sigma[-1])
                return 0
            grid = self._next + step * np.arange(int(np.floor((t[-1] - self._next) / step + 1e-9)) + 1)
            index = np.searchsorted(t, grid, side="right") - 1
            values = np.where(index >= 0, sigma[np.maximum(index, 0)], np.nan if self._held is None else self._held)
            keep = np.isfinite(values)
            if keep.any():
                self._outlet.push_chunk(values[keep][:, None], list(grid[keep]))
            self._next = float(grid[-1] + step)
            self._held = float(sigma[-1])
            return int(keep.sum())


def destroy_outlet(outlet) -> None:
    """Destroy a ``pylsl.StreamOutlet`` at once (pylsl only does it when the object is collected); its
    handle is cleared, so the collector's later call is a no-op (liblsl deletes a null outlet harmlessly)."""
    import ctypes

    lsl()
    from pylsl.lib import lib

    handle = getattr(outlet, "obj", None)
    if handle:
        outlet.obj = ctypes.c_void_p(None)
        lib.lsl_destroy_outlet(handle)


def semg_outlet(name: str, channels: int, rate_hz: float, source_id: str | None = None, labels=None):
    """A ``pylsl.StreamOutlet`` of type ``EMG`` with double samples (a file's values pass unchanged)."""
    pylsl = lsl()
    info = pylsl.StreamInfo(name, "EMG", int(channels), float(rate_hz), pylsl.cf_double64, source_id or name)
    info.set_channel_labels(list(labels) if labels is not None else [f"ch{k + 1}" for k in range(channels)])
    return pylsl.StreamOutlet(info)


def stream_file(
    t: np.ndarray,
    signal: np.ndarray,
    rate_hz: float | None = None,
    loop: bool = False,
    name: str = "SemgFile",
    channel_names: list[str] | None = None,
    stop: threading.Event | None = None,
    chunk_s: float = 0.01,
    on_started: Callable[[float], None] | None = None,
) -> int:
    """Stream an sEMG recording as an LSL outlet (type ``EMG``) in real time.

    Sample k is stamped ``t0 + k / rate`` on the local LSL clock (t0 = when streaming starts) and pushed
    when that time comes, in chunks of ``chunk_s``, as an armband's driver would.

    Args:
        t: Shape (n,), the recording's times [s] (its rate is read from them unless ``rate_hz`` is given).
        signal: Shape (n, channels), raw sEMG.
        rate_hz: stream at this rate instead [Hz], in STREAM_RATE's range (the recording then plays faster or
            slower); the recording's own rate must be >= MIN_RATE_HZ (check_stream_rate).
        loop: start again at the end, until ``stop`` is set.
        name: the stream's name (also its source id).
        channel_names: channel labels; ``ch1..chN`` when None.
        stop: set it to end streaming (Ctrl-C ends it too).
        chunk_s: push period [s].
        on_started: called with t0 once the outlet exists.

    Returns:
        The number of samples pushed.
    """
    signal = np.asarray(signal, dtype=float)
    t = np.asarray(t, dtype=float)
    if signal.ndim != 2 or signal.shape[0] < 2 or len(t) != signal.shape[0]:
        raise SignalError(f"an sEMG recording to stream needs shape (n >= 2, channels) and n times, got {signal.shape}")
    rate = check_stream_rate(float(np.round(1.0 / np.median(np.diff(t)), 6)), rate_hz)
    if not 0 < chunk_s <= 1:
        raise InvalidParameterError(f"chunk_s must be in (0, 1] s, got {chunk_s}")
    pylsl = lsl()
    outlet = semg_outlet(name, signal.shape[1], rate, name, channel_names)
    stop = stop or threading.Event()
    n = signal.shape[0]
    t0 = pylsl.local_clock()
    if on_started is not None:
        on_started(t0)
    pushed = 0
    per_chunk = max(1, int(round(chunk_s * rate)))
    while not stop.is_set():
        due = t0 + (pushed + per_chunk) / rate  # when the chunk's last sample is captured
        wait = due - pylsl.local_clock()
        if wait > 0 and stop.wait(wait):
            break
        now_count = int(np.floor((pylsl.local_clock() - t0) * rate)) + 1  # samples captured by now
        count = max(per_chunk, now_count - pushed)
        if not loop:
            count = min(count, n - pushed)
        index = (pushed + np.arange(count)) % n
        stamps = t0 + (pushed + np.arange(count)) / rate
        outlet.push_chunk(signal[index], list(stamps))
        pushed += count
        if not loop and pushed >= n:
            break
    del outlet  # closes the stream: inlets see it vanish
    return pushed
