"""How a live stream is used: channel picks, the notch, the limits on rate, staleness and history."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError
from app.semg.calibration import MAX_CHANNELS
from app.semg.filters import MAINS_HZ

__all__ = ["MIN_RATE_HZ", "LiveConfig", "parse_channels"]

MIN_RATE_HZ = 500.0  # the lowest sEMG rate a live stream may have (LiveConfig.min_rate_hz)


@dataclass(frozen=True)
class LiveConfig:
    """How a live stream is used.

    Attributes:
        channels: channel numbers to use, 1 = the first (as ``ch1`` of an sEMG CSV); all when None.
        mains_hz: mains frequency of the notch, 50 or 60 [Hz] (a calibration's own value wins).
        min_rate_hz: lowest accepted sampling rate [Hz] (the 20 Hz high-pass and the 200 ms RMS
            window of Sec. IV-A need the sEMG band, which reaches a few hundred Hz).
        stale_s: the stream is stale after this long without data [s].
        buffer_s: raw history kept for recordings [s] at the stream's rate (at most 256 MB of it).
        gap_factor: a step between timestamps longer than this many sample periods is a gap.
        reconnect_every_s: how often a lost stream is looked for [s].
        resolve_wait_s: how long each look for a lost stream waits for answers [s].
        connect_wait_s: how long connecting waits for the stream to answer [s]; a stream named by
            type, name or source_id connects as soon as it does, so only "not found" takes this long
            (and half a second more, to list the streams that were seen).
        rate_estimate_s: for irregular-rate streams, the span of timestamps the rate is measured
            on before processing starts [s].
    """

    channels: tuple[int, ...] | None = None
    mains_hz: float = 50.0
    min_rate_hz: float = MIN_RATE_HZ
    stale_s: float = 0.5
    buffer_s: float = 600.0
    gap_factor: float = 1.5
    reconnect_every_s: float = 0.5
    resolve_wait_s: float = 0.5
    connect_wait_s: float = 2.0
    rate_estimate_s: float = 0.25

    def __post_init__(self) -> None:
        if self.channels is not None:
            channels = tuple(int(c) for c in self.channels)
            if not channels or min(channels) < 1 or len(set(channels)) != len(channels):
                raise InvalidParameterError(
                    f"channels must be distinct channel numbers >= 1 (1 = the first channel), got {list(self.channels)}"
                )
            object.__setattr__(self, "channels", channels)
        if self.mains_hz not in MAINS_HZ:
            raise InvalidParameterError(f"mains_hz must be 50 or 60, got {self.mains_hz}")
        positive = ("min_rate_hz", "stale_s", "buffer_s", "reconnect_every_s", "resolve_wait_s", "connect_wait_s")
        for name in (*positive, "rate_estimate_s"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise InvalidParameterError(f"{name} must be a finite number > 0, got {value}")
        if not self.gap_factor > 1:
            raise InvalidParameterError(f"gap_factor must be > 1 sample period, got {self.gap_factor}")


def parse_channels(text: str | None) -> tuple[int, ...] | None:
    """Channel numbers from text such as ``1-4,7`` (1 = the first channel); None for ``''`` or ``all``."""
    if text is None or str(text).strip().lower() in ("", "all"):
        return None
    channels: list[int] = []
    for part in str(text).split(","):
        first, sep, last = part.strip().partition("-")
        try:
            low, high = int(first), int(last) if sep else int(first)
        except ValueError:
            raise InvalidParameterError(
                f"cannot read the channels {str(text)[:60]!r}; write channel numbers from 1, e.g. 1-4,7 (or all)"
            ) from None
        if not 1 <= low <= high <= MAX_CHANNELS:
            raise InvalidParameterError(
                f"channel range {part.strip()[:40]!r} is not within 1..{MAX_CHANNELS}: "
                "channel numbers >= 1, low to high"
            )
        channels += list(range(low, high + 1))
    return LiveConfig(channels=tuple(channels)).channels  # checks they are distinct and >= 1
