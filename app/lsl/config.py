"""How a live stream is used: channel picks, the notch, the limits on rate, staleness and history."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError
from app.parameters import check_bounds, parameter, specs
from app.semg.calibration import MAX_CHANNELS
from app.semg.filters import DEFAULT_MAINS_HZ, MAINS_CHOICES

__all__ = ["MAX_CHANNEL_TEXT", "MIN_RATE_HZ", "LiveConfig", "parse_channels"]

MIN_RATE_HZ = 500.0  # the lowest sEMG rate a live stream may have (LiveConfig.min_rate_hz)


@dataclass(frozen=True)
class LiveConfig:
    """How a live stream is used; every field but ``channels`` is a declared parameter (app.parameters).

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
    mains_hz: float = parameter(
        DEFAULT_MAINS_HZ, "mains frequency of the notch (a calibration's own value wins)", unit="Hz",
        choices=MAINS_CHOICES,
    )  # fmt: skip
    min_rate_hz: float = parameter(MIN_RATE_HZ, "lowest accepted sampling rate", unit="Hz", low=0.0, low_open=True)
    stale_s: float = parameter(0.5, "stale after this long without data", unit="s", low=0.0, low_open=True)
    buffer_s: float = parameter(600.0, "raw history kept for recordings", unit="s", low=0.0, low_open=True)
    gap_factor: float = parameter(1.5, "a step longer than this many sample periods is a gap", low=1.0, low_open=True)
    reconnect_every_s: float = parameter(0.5, "how often a lost stream is looked for", unit="s", low=0.0, low_open=True)
    resolve_wait_s: float = parameter(
        0.5, "how long each look for a lost stream waits for answers", unit="s", low=0.0, low_open=True
    )
    connect_wait_s: float = parameter(
        2.0, "how long connecting waits for the stream to answer", unit="s", low=0.0, low_open=True
    )
    rate_estimate_s: float = parameter(
        0.25, "span of timestamps an irregular stream's rate is measured on", unit="s", low=0.0, low_open=True
    )

    def __post_init__(self) -> None:
        if self.channels is not None:
            channels = tuple(self.channels)
            whole = all(isinstance(c, int | np.integer) and not isinstance(c, bool) for c in channels)
            if not whole or not channels or len(channels) > MAX_CHANNELS:
                raise InvalidParameterError(
                    f"channels must be 1 to {MAX_CHANNELS} distinct whole channel numbers >= 1 (1 = the first channel)"
                )
            channels = tuple(int(c) for c in channels)
            if min(channels) < 1 or max(channels) > MAX_CHANNELS or len(set(channels)) != len(channels):
                raise InvalidParameterError(
                    f"channels must be distinct channel numbers in 1..{MAX_CHANNELS} (1 = the first channel), got "
                    f"{len(channels)} of them from {min(channels)} to {max(channels)}"
                )
            object.__setattr__(self, "channels", channels)
        check_bounds(self)  # NaN, inf, text and out-of-range values, each with the field's range
        for spec in specs(LiveConfig):
            object.__setattr__(self, spec.name, float(getattr(self, spec.name)))


MAX_CHANNEL_TEXT = 1000  # characters of a channel list (1024 channels fit as ranges; longer text is refused unread)
_RANGE = re.compile(r"\s*([0-9]{1,12})\s*(?:-\s*([0-9]{1,12})\s*)?")  # ASCII digits only: no "1_0", no other scripts


def parse_channels(text: str | None) -> tuple[int, ...] | None:
    """Channel numbers from text such as ``1-4,7`` (1 = the first channel); None for ``''`` or ``all``.

    The list is refused by its length and its count of channels before anything is expanded, and
    messages quote at most a few characters of it.
    """
    if text is None or str(text).strip().lower() in ("", "all"):
        return None
    text = str(text)
    if len(text) > MAX_CHANNEL_TEXT:
        raise InvalidParameterError(
            f"the channel list has {len(text)} characters, more than the {MAX_CHANNEL_TEXT} one may have; write "
            f"ranges of channel numbers 1..{MAX_CHANNELS}, e.g. 1-8"
        )
    ranges: list[tuple[int, int]] = []
    count = 0
    for part in text.split(","):
        match = _RANGE.fullmatch(part)
        if match is None:
            raise InvalidParameterError(
                f"cannot read the channels {text[:40]!r}; write channel numbers from 1, e.g. 1-4,7 (or all)"
            )
        low = int(match.group(1))
        high = int(match.group(2)) if match.group(2) is not None else low
        if not 1 <= low <= high <= MAX_CHANNELS:
            raise InvalidParameterError(
                f"channel range {part.strip()[:20]!r} is not within 1..{MAX_CHANNELS}: "
                "channel numbers >= 1, low to high"
            )
        count += high - low + 1
        if count > MAX_CHANNELS:  # before the ranges are expanded
            raise InvalidParameterError(
                f"the channel list names more than {MAX_CHANNELS} channels; an armband has at most {MAX_CHANNELS}"
            )
        ranges.append((low, high))
    channels = [c for low, high in ranges for c in range(low, high + 1)]
    seen: set[int] = set()
    for channel in channels:
        if channel in seen:
            raise InvalidParameterError(f"channel {channel} is given twice in the channel list; give each channel once")
        seen.add(channel)
    return tuple(channels)
