"""The raw sEMG of a take: what to save beside a demonstration recorded with a live stream.

The demonstration's samples and the sEMG samples share one clock (this machine's LSL
``local_clock``, with the stream's time correction applied), so the saved pair replays offline as it
was seen live. The saved sEMG starts ``preroll_s`` before the take: the notch and high-pass filters
of the chain have a memory, and a replay that starts with them at rest settles within about 2 s
(to 1e-9 in sigma on the shipped samples); 5 s leaves a margin.
"""

from __future__ import annotations

import numpy as np

from app.errors import InvalidParameterError
from app.lsl.errors import StreamError
from app.lsl.inlet import LiveSemg
from app.lsl.ring import SemgSegment

__all__ = ["PREROLL_S", "take_semg"]

PREROLL_S = 5.0


def take_semg(
    live: LiveSemg, t_first: float, t_last: float, preroll_s: float = PREROLL_S, wait_s: float = 1.0
) -> SemgSegment:
    """The raw samples for a take from ``t_first - preroll_s`` to just after ``t_last``.

    Args:
        live: the connected stream.
        t_first: time of the take's first demonstration sample, on the local LSL clock [s].
        t_last: time of its last sample [s].
        preroll_s: sEMG kept before the take, for the filters to settle on replay [s].
        wait_s: how long to wait for the samples of the take's end to arrive (transport latency) [s].

    Returns:
        The samples as they arrived (gaps are jumps in ``t``), covering the take up to one sample
        period beyond each end when the stream had them.

    Raises:
        StreamError: the stream holds no sample of the take (it was not streaming, or the take is
            older than the history kept).
    """
    if not t_last >= t_first:
        raise InvalidParameterError(f"a take ends after it starts, got {t_first} .. {t_last} s")
    if preroll_s < 0:
        raise InvalidParameterError(f"preroll_s must be >= 0 s, got {preroll_s}")
    period = 1.0 / live.rate_hz if live.rate_hz else 0.0
    live.wait_for(t_last + period, wait_s)  # the newest samples may still be in transit
    segment = live.segment(t_first - preroll_s, t_last + 1.5 * period)
    inside = np.count_nonzero((segment.t >= t_first) & (segment.t <= t_last))
    if inside == 0:
        span = live.span()
        held = "nothing" if span is None else f"{span[0]:.3f}-{span[1]:.3f} s"
        raise StreamError(
            f"stream {live.stream.name!r} holds no sEMG sample of the take {t_first:.3f}-{t_last:.3f} s "
            f"(it holds {held}); keep the stream connected while recording"
        )
    return segment
