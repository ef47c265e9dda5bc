"""What a live stream reports: its state and the gaps in what it sent."""

from __future__ import annotations

from dataclasses import dataclass

from app.lsl.discovery import StreamDescription

__all__ = ["Gap", "LiveStatus"]


@dataclass(frozen=True)
class Gap:
    """Samples that never arrived.

    Attributes:
        t_before: timestamp of the last sample before the gap [s].
        t_after: timestamp of the first sample after it [s].
        missing: about how many samples are missing at the stream's rate.
    """

    t_before: float
    t_after: float
    missing: int

    def to_dict(self) -> dict:
        return {"t_before": self.t_before, "t_after": self.t_after, "missing": self.missing}


@dataclass(frozen=True)
class LiveStatus:
    """A snapshot of a live stream for the GUI, the API and the command line.

    Attributes:
        state: ``connected``, ``stale`` (no data for ``stale_s``), ``lost`` (the outlet vanished,
            looking for it) or ``closed``.
        stream: the stream's description.
        channels: the channel numbers used (1-based).
        rate_hz: the rate the chain runs at [Hz] (measured for irregular streams; None before).
        samples: samples received and used.
        dropped: samples dropped because they held NaN or inf, or went back in time.
        gaps: number of gaps recorded.
        t_last: timestamp of the newest sample on the local LSL clock [s], None before the first.
        age_s: time since the newest data arrived [s].
        sigma: the newest stiffness (eq. 1), None without calibration or before data.
        envelope_sum: the newest sum over channels of the RMS envelopes.
        calibrated: whether a calibration is set.
        reconnects: how many times the stream came back after being lost.
        time_correction_s: the clock offset liblsl applies to the stream's timestamps [s].
        message: what the user should know ('' when all is well).
    """

    state: str
    stream: StreamDescription
    channels: tuple[int, ...]
    rate_hz: float | None
    samples: int
    dropped: int
    gaps: int
    t_last: float | None
    age_s: float | None
    sigma: float | None
    envelope_sum: float | None
    calibrated: bool
    reconnects: int
    time_correction_s: float | None
    message: str

    @property
    def stale(self) -> bool:
        return self.state in ("stale", "lost")

    def to_dict(self) -> dict:
        return {
            "state": self.state,
            "stale": self.stale,
            "stream": self.stream.to_dict(),
            "channels": list(self.channels),
            "rate_hz": self.rate_hz,
            "samples": self.samples,
            "dropped": self.dropped,
            "gaps": self.gaps,
            "t_last": self.t_last,
            "age_s": self.age_s,
            "sigma": self.sigma,
            "envelope_sum": self.envelope_sum,
            "calibrated": self.calibrated,
            "reconnects": self.reconnects,
            "time_correction_s": self.time_correction_s,
            "message": self.message,
        }
