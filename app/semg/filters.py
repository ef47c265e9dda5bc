"""The sEMG processing chain of paper 000 Sec. IV-A: notch, high-pass, RMS envelope.

Per channel: a 50 Hz notch (60 Hz selectable) against mains hum, a 20 Hz high-pass against
baseline wander and motion artefacts, and the root mean square over a 200 ms running window. The
chain (:class:`EmgChain`) is causal and keeps its state, so the same object serves a replayed
recording and a live stream: feeding a recording in chunks gives the same envelope as feeding it
whole.

A causal window ending at sample k describes the muscles half a window (100 ms) earlier. Offline,
where the whole recording is at hand, :func:`envelope` centres the window on each sample instead
(``alignment="centred"``, the default): the same filters, the same window length, no lag.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from app.errors import InvalidParameterError, SignalError
from app.parameters import check_bounds, js_number, parameter

__all__ = [
    "DEFAULT_MAINS_HZ",
    "ALIGNMENTS",
    "MAINS_CHOICES",
    "MAINS_HZ",
    "MAX_SEMG_RATE_HZ",
    "EmgChain",
    "EmgChainConfig",
    "centred_rms",
    "check_notch_rate",
    "envelope",
]

ALIGNMENTS = ("centred", "causal")
MAINS_HZ = (50.0, 60.0)  # the mains frequencies the notch is made for [Hz]
DEFAULT_MAINS_HZ = MAINS_HZ[0]  # the mains notched unless told otherwise (Europe's 50 Hz) [Hz]
MAINS_CHOICES = tuple(js_number(m) for m in MAINS_HZ)  # the declared choices ("50", "60"), as every face words them
MAX_SEMG_RATE_HZ = 100_000.0
"""[Hz], the highest sEMG rate: surface EMG amplifiers record at 1-10 kHz, intramuscular EMG up to
about 50 kHz. A live chain keeps one RMS window (0.2 s) of samples per channel; this bounds it
(20,000 samples a channel) before it is allocated."""

_REBASE = 2**12  # samples between re-basings of the running sums (4 s at 1 kHz)


def check_notch_rate(rate_hz: float, mains_hz: float) -> None:
    """Refuse a sampling rate too low for the mains notch (its Nyquist frequency must clear it by 5 %)."""
    if rate_hz / 2 <= mains_hz * 1.05:
        raise InvalidParameterError(
            f"an sEMG rate of {rate_hz:g} Hz cannot carry the {mains_hz:g} Hz notch; "
            f"the rate must be above {2.1 * mains_hz:g} Hz (1000 Hz is usual)"
        )


@dataclass(frozen=True)
class EmgChainConfig:
    """Parameters of the processing chain.

    Attributes:
        rate_hz: sampling rate of the raw signal [Hz], above 2.1 mains_hz (the notch needs it).
        mains_hz: mains frequency to notch out, 50 or 60 [Hz].
        notch_q: quality factor of the notch (bandwidth = mains_hz / notch_q).
        highpass_hz: cut-off of the high-pass [Hz], below the Nyquist frequency rate_hz / 2.
        highpass_order: order of the Butterworth high-pass.
        window_s: length of the RMS window [s] (at least one sample at rate_hz).
    """

    rate_hz: float = parameter(
        1000.0, "sampling rate of the raw sEMG", unit="Hz", low=0.0, low_open=True, high=MAX_SEMG_RATE_HZ
    )
    mains_hz: float = parameter(DEFAULT_MAINS_HZ, "mains frequency to notch", unit="Hz", choices=MAINS_CHOICES)
    notch_q: float = parameter(
        30.0, "quality factor of the notch (bandwidth = mains / Q)", low=0.0, low_open=True, high=1000.0
    )
    highpass_hz: float = parameter(20.0, "cut-off of the high-pass", unit="Hz", low=0.0, low_open=True)
    highpass_order: int = parameter(4, "order of the Butterworth high-pass", low=1, high=16)
    window_s: float = parameter(0.2, "length of the RMS window", unit="s", low=0.0, low_open=True, high=10.0)

    def __post_init__(self) -> None:
        check_bounds(self)  # NaN, inf, text and out-of-range values, each with the field's range
        for name in ("rate_hz", "mains_hz", "notch_q", "highpass_hz", "window_s"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "highpass_order", int(self.highpass_order))
        # What one field's bounds cannot say: the notch and the high-pass must fit under Nyquist.
        check_notch_rate(self.rate_hz, self.mains_hz)
        nyquist = self.rate_hz / 2
        if not self.highpass_hz < nyquist:
            raise InvalidParameterError(
                f"highpass_hz must be in (0, {nyquist:g}) Hz (below half the rate of {self.rate_hz:g} Hz), "
                f"got {self.highpass_hz:g} Hz"
            )
        if self.window_samples < 1:
            raise InvalidParameterError(
                f"window_s, the RMS window, must hold at least one sample ({1 / self.rate_hz:g} s at "
                f"{self.rate_hz:g} Hz), got {self.window_s:g} s"
            )

    @property
    def window_samples(self) -> int:
        """Samples in the RMS window."""
        return int(round(self.window_s * self.rate_hz))

    def sos(self) -> np.ndarray:
        """Second-order sections of notch followed by high-pass."""
        b, a = scipy.signal.iirnotch(self.mains_hz, self.notch_q, fs=self.rate_hz)
        notch = scipy.signal.tf2sos(b, a)
        highpass = scipy.signal.butter(self.highpass_order, self.highpass_hz, "highpass", fs=self.rate_hz, output="sos")
        return np.vstack([notch, highpass])


@dataclass
class EmgChain:
    """The stateful, causal chain for ``channels`` channels.

    Attributes:
        config: the chain's parameters.
        channels: number of channels (>= 1).
    """

    config: EmgChainConfig
    channels: int
    _sos: np.ndarray = field(init=False, repr=False)
    _zi: np.ndarray = field(init=False, repr=False)
    _history: np.ndarray = field(init=False, repr=False)
    _total: np.ndarray = field(init=False, repr=False)
    _count: int = field(init=False, repr=False, default=0)

    def __post_init__(self) -> None:
        if self.channels < 1:
            raise InvalidParameterError(f"an sEMG chain needs at least one channel, got {self.channels}")
        self._sos = self.config.sos()
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next sample starts a new recording."""
        self._zi = np.zeros((self._sos.shape[0], 2, self.channels))
        window = self.config.window_samples
        self._history = np.zeros((window, self.channels))  # the last `window` squared samples
        self._total = np.zeros(self.channels)  # running sum of squares (cumulative)
        self._count = 0

    def process(self, chunk: np.ndarray) -> np.ndarray:
        """Feed raw samples, get the RMS envelope at the same samples.

        Args:
            chunk: Shape (k, channels), raw sEMG in the device's unit.

        Returns:
            Shape (k, channels), RMS over the last window (shorter at the very start).
        """
        chunk = np.asarray(chunk, dtype=float)
        if chunk.ndim != 2 or chunk.shape[1] != self.channels:
            raise SignalError(f"expected samples of shape (k, {self.channels}), got {chunk.shape}")
        if chunk.shape[0] == 0:
            return np.zeros((0, self.channels))
        if not np.isfinite(chunk).all():
            raise SignalError("the sEMG signal holds NaN or inf")
        filtered, self._zi = scipy.signal.sosfilt(self._sos, chunk, axis=0, zi=self._zi)
        squares = filtered * filtered
        # The running sums are re-based every _REBASE samples, counted from the first sample, so
        # that they stay small however long a live stream runs (their rounding grows with their size);
        # splitting at those samples keeps chunked and whole processing identical.
        parts = []
        start = 0
        while start < len(squares):
            stop = min(len(squares), start + _REBASE - self._count % _REBASE)
            parts.append(self._rms(squares[start:stop]))
            start = stop
            if self._count % _REBASE == 0:
                base = self._history[0].copy()
                self._history -= base
                self._total = self._total - base
        return parts[0] if len(parts) == 1 else np.vstack(parts)

    def _rms(self, squares: np.ndarray) -> np.ndarray:
        """RMS over the last window of each of these squared, filtered samples (shape (k, channels))."""
        window = self.config.window_samples
        k = squares.shape[0]
        # Window sums from cumulative sums carried across chunks: the carried total is the first
        # term of the running sum, so the additions are the same, in the same order, whatever the
        # chunking, and chunked and whole processing agree to the bit (adding it afterwards did not).
        cumulative = np.cumsum(np.vstack([self._total, squares]), axis=0)[1:]
        extended = np.vstack([self._history, cumulative])  # cumulative sums of the last window + chunk
        lagged = extended[:k]
        counts = np.minimum(self._count + np.arange(1, k + 1), window)
        if self._count < window:
            # Before a full window has passed, the lag reaches back before the first sample.
            lag_index = self._count + np.arange(1, k + 1) - window
            lagged = np.where((lag_index <= 0)[:, None], 0.0, lagged)
        mean_square = np.maximum(cumulative - lagged, 0.0) / counts[:, None]
        self._history = extended[-window:]
        self._total = cumulative[-1]
        self._count += k
        return np.sqrt(mean_square)


def envelope(signal: np.ndarray, config: EmgChainConfig, alignment: str = "centred") -> np.ndarray:
    """The RMS envelope of a whole recording, shape (n, channels).

    Args:
        signal: Shape (n, channels) or (n,), raw sEMG.
        config: the chain's parameters.
        alignment: ``centred``: the RMS over the window centred on each sample (offline, no lag);
            ``causal``: the window ending at each sample, exactly what a live stream gets from
            :class:`EmgChain` (half a window late).
    """
    if alignment not in ALIGNMENTS:
        raise InvalidParameterError(f"the sEMG alignment must be one of {' | '.join(ALIGNMENTS)}, got {alignment!r}")
    signal = np.asarray(signal, dtype=float)
    if signal.ndim == 1:
        signal = signal[:, None]
    if alignment == "causal":
        return EmgChain(config, signal.shape[1]).process(signal)
    if signal.shape[0] and not np.isfinite(signal).all():
        raise SignalError("the sEMG signal holds NaN or inf")
    filtered = scipy.signal.sosfilt(config.sos(), signal, axis=0)  # the live chain's filters
    return centred_rms(filtered, config.window_samples)


def centred_rms(filtered: np.ndarray, window: int) -> np.ndarray:
    """RMS over samples k - (window - 1) // 2 .. k + window // 2 (fewer at the ends), shape (n, channels).

    Args:
        filtered: Shape (n, channels), the filtered signal.
        window: the window length in samples, >= 1.
    """
    n = filtered.shape[0]
    cumulative = np.zeros((n + 1, filtered.shape[1]))
    np.cumsum(filtered * filtered, axis=0, out=cumulative[1:])
    k = np.arange(n)
    low = np.clip(k - (window - 1) // 2, 0, n)
    high = np.clip(k + window // 2 + 1, 0, n)
    mean_square = (cumulative[high] - cumulative[low]) / (high - low)[:, None]
    return np.sqrt(np.maximum(mean_square, 0.0))
