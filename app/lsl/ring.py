"""A bounded, thread-safe history of live sEMG samples with their timestamps.

The newest ``capacity`` samples are kept; older ones are overwritten. A recording asks for the
samples between two times and gets exactly the samples that arrived (a stall or a drop-out shows as
a jump in ``t``, never as invented samples).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError

__all__ = ["SampleRing", "SemgSegment"]


@dataclass(frozen=True)
class SemgSegment:
    """Samples taken from the ring.

    Attributes:
        t: Shape (n,), timestamps on this machine's LSL clock (``local_clock``) [s].
        signal: Shape (n, channels), raw sEMG in the device's unit.
        envelope_sum: Shape (n,), sum over channels of the RMS envelopes (eq. 1's numerator).
    """

    t: np.ndarray
    signal: np.ndarray
    envelope_sum: np.ndarray


class SampleRing:
    """Ring buffer of (t, raw sample, envelope sum).

    Args:
        capacity: samples kept (>= 1).
        channels: channels per sample (>= 1).
    """

    def __init__(self, capacity: int, channels: int) -> None:
        if capacity < 1 or channels < 1:
            raise InvalidParameterError(f"a sample ring needs capacity and channels >= 1, got {capacity}, {channels}")
        self._t = np.empty(capacity)
        self._signal = np.empty((capacity, channels))
        self._env = np.empty(capacity)
        self._end = 0  # total samples ever appended
        self._lock = threading.Lock()
        self.capacity = capacity
        self.channels = channels

    def __len__(self) -> int:
        return min(self._end, self.capacity)

    def append(self, t: np.ndarray, signal: np.ndarray, envelope_sum: np.ndarray) -> None:
        """Add samples, shapes (k,), (k, channels), (k,); times must follow the ones already held."""
        k = len(t)
        if k == 0:
            return
        if k > self.capacity:  # only the newest fit
            t, signal, envelope_sum = t[-self.capacity :], signal[-self.capacity :], envelope_sum[-self.capacity :]
            with self._lock:
                self._end += k - self.capacity
            k = self.capacity
        with self._lock:
            index = (self._end + np.arange(k)) % self.capacity
            self._t[index] = t
            self._signal[index] = signal
            self._env[index] = envelope_sum
            self._end += k

    def _ordered(self, start: int, stop: int) -> np.ndarray:
        return np.arange(start, stop) % self.capacity

    def latest(self) -> tuple[float, float] | None:
        """The newest (t, envelope sum), None while empty."""
        with self._lock:
            if self._end == 0:
                return None
            i = (self._end - 1) % self.capacity
            return float(self._t[i]), float(self._env[i])

    def span(self) -> tuple[float, float] | None:
        """Times of the oldest and the newest samples held, None while empty."""
        with self._lock:
            if self._end == 0:
                return None
            first = max(0, self._end - self.capacity) % self.capacity
            return float(self._t[first]), float(self._t[(self._end - 1) % self.capacity])

    def between(self, t_start: float, t_end: float) -> SemgSegment:
        """Copies of the samples with t_start <= t <= t_end."""
        with self._lock:
            index = self._ordered(max(0, self._end - self.capacity), self._end)
            t = self._t[index]
            lo, hi = np.searchsorted(t, t_start, "left"), np.searchsorted(t, t_end, "right")
            chosen = index[lo:hi]
            return SemgSegment(self._t[chosen].copy(), self._signal[chosen].copy(), self._env[chosen].copy())
