"""Screening a live stream's chunks before the sEMG chain: samples that cannot be used, and an irregular rate.

A chunk loses its non-finite samples (recorded as a gap later, from the jump in ``t``) and the samples
whose timestamps are not after the previous ones. An irregular stream (nominal rate 0) has no rate for
the chain until its timestamps have spanned ``rate_estimate_s``: :class:`RateEstimate` holds its samples
until then and measures the rate from the median step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.semg.filters import MAX_SEMG_RATE_HZ

__all__ = ["RateEstimate", "Screened", "screen_chunk"]


@dataclass(frozen=True)
class Screened:
    """A chunk's usable samples.

    Attributes:
        x: Shape (k, c), the picked channels of the samples kept.
        t: Shape (k,), their timestamps [s], increasing and after the previous chunk's.
        notes: one message per kind of sample dropped (empty when none was).
        dropped: how many samples were dropped.
    """

    x: np.ndarray
    t: np.ndarray
    notes: tuple[str, ...]
    dropped: int


def screen_chunk(x: np.ndarray, t: np.ndarray, last_t: float, picks: list[int], name: str) -> Screened:
    """The samples of a chunk the chain can use.

    Args:
        x: Shape (k, C), the chunk as pulled (every channel of the stream).
        t: Shape (k,), its timestamps [s].
        last_t: the newest timestamp already used (-inf before the first).
        picks: the channels used (0-based), in order.
        name: the stream's name, for the messages.
    """
    x = x[:, picks].astype(float)
    notes, dropped = [], 0
    finite = np.isfinite(x).all(axis=1)
    if not finite.all():
        bad_row = int(np.argmax(~finite))
        bad_channel = picks[int(np.argmax(~np.isfinite(x[bad_row])))] + 1
        notes.append(
            f"stream {name!r} sent non-finite samples (NaN or inf, first on channel {bad_channel} "
            f"at t = {t[bad_row]:.3f} s); {int((~finite).sum())} sample(s) dropped and recorded as a gap"
        )
        dropped += int((~finite).sum())
        x, t = x[finite], t[finite]
    increasing = t > np.maximum.accumulate(np.r_[last_t, t[:-1]])
    if not increasing.all():
        notes.append(
            f"stream {name!r} sent {int((~increasing).sum())} sample(s) with timestamps not after "
            "the previous ones; they were dropped"
        )
        dropped += int((~increasing).sum())
        x, t = x[increasing], t[increasing]
    return Screened(x, t, tuple(notes), dropped)


class RateEstimate:
    """The rate of an irregular stream, from the median step of its first ``rate_estimate_s`` of timestamps.

    Args:
        name: the stream's name, for the messages.
        rate_estimate_s: how long a span of timestamps the estimate waits for [s].
        min_rate_hz: the lowest rate the sEMG chain takes [Hz] (the highest is MAX_SEMG_RATE_HZ).
    """

    def __init__(self, name: str, rate_estimate_s: float, min_rate_hz: float) -> None:
        self.name, self.rate_estimate_s, self.min_rate_hz = name, rate_estimate_s, min_rate_hz
        self._pending_t: list[np.ndarray] = []
        self._pending_x: list[np.ndarray] = []

    def add(self, x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, float | None, str | None]:
        """Hold a chunk until the rate is known.

        Returns:
            (x, t, rate, warning): every sample held so far and the rate [Hz] once it is known; else no
            samples, no rate, and a warning when the measured rate is outside the chain's range (those
            samples are dropped and the estimate starts again).
        """
        self._pending_x.append(x)
        self._pending_t.append(t)
        t_all = np.concatenate(self._pending_t)
        if len(t_all) < 3 or t_all[-1] - t_all[0] < self.rate_estimate_s:
            return x[:0], t[:0], None, None
        step = float(np.median(np.diff(t_all)))
        rate = 1.0 / step if step > 0 else np.inf
        if not self.min_rate_hz <= rate <= MAX_SEMG_RATE_HZ:  # the chain's range, checked here
            self._pending_t.clear()
            self._pending_x.clear()
            where = (
                f"below the {self.min_rate_hz:g} Hz the sEMG chain needs"
                if rate < self.min_rate_hz
                else f"above the {MAX_SEMG_RATE_HZ:g} Hz an sEMG rate may have (are its timestamps in seconds?)"
            )
            warning = (
                f"stream {self.name!r} sends samples at about {rate:.6g} Hz (irregular rate), {where}; "
                "its samples are not used"
            )
            return x[:0], t[:0], None, warning
        x_all = np.concatenate(self._pending_x)
        self._pending_t.clear()
        self._pending_x.clear()
        return x_all, t_all, rate, None
