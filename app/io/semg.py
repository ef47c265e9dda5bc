"""The sEMG CSV and the calibration JSON (docs/formats.md)."""

from __future__ import annotations

import json
import os

import numpy as np

from app.errors import DemonstrationError, InvalidParameterError, SignalError
from app.io.table import check_times, csv_text, numeric_table, read_text
from app.semg import Calibration, SemgRecording
from app.semg.filters import MAX_SEMG_RATE_HZ

__all__ = [
    "MIN_CALIBRATION_S",
    "MissingRateError",
    "check_calibration_length",
    "parse_calibration_json",
    "parse_semg_csv",
    "read_calibration",
    "read_semg",
    "semg_csv",
]

MIN_CALIBRATION_S = 2.0
"""[s], the shortest sEMG recording an MVC calibration is made from: a contraction lasts 1-3 s, and
the 200 ms RMS window must settle before it (the protocol's three contractions take about 20 s)."""


class MissingRateError(SignalError):
    """An sEMG file without a t column was given no rate (each face names its own way to give one)."""


def check_calibration_length(recording: SemgRecording) -> None:
    """Refuse an sEMG recording too short to hold a contraction, before the calibration looks at its signal
    (which would call a few samples "saturated" or "flat")."""
    n = recording.signal.shape[0]
    span = n / recording.rate_hz
    if span < MIN_CALIBRATION_S:
        raise SignalError(
            f"the sEMG recording has {n} samples ({span:.3g} s at {recording.rate_hz:g} Hz); an MVC calibration "
            f"needs at least {MIN_CALIBRATION_S:g} s with the hand stiffened fully for 1-3 s, three times "
            "(about 20 s in all)"
        )


_TIME_NAMES = ("t", "time", "timestamp", "time_s")


def parse_semg_csv(text: str, rate_hz: float | None = None) -> SemgRecording:
    """An sEMG recording from CSV text: with or without header, with or without a time column.

    Without a time column the rate must be given; with one, the rate is read from the median step of
    ``t`` and a given rate is not used (``SemgRecording.timed`` says so). Any number of channels >= 1
    is accepted. Steps longer than 1.5 periods are gaps (no sample is invented for them).
    """
    try:
        header, body = numeric_table(text, "sEMG", header_optional=True)
    except DemonstrationError as error:
        raise SignalError(str(error)) from None
    names = header if header is not None else [f"ch{k + 1}" for k in range(body.shape[1])]
    time_columns = [k for k, name in enumerate(names) if name in _TIME_NAMES]
    channels = [k for k in range(len(names)) if k not in time_columns]
    if not channels:
        raise SignalError("the sEMG file has a time column but no channel columns; it needs at least one channel")
    if body.shape[0] < 2:
        raise SignalError(f"the sEMG file has {body.shape[0]} sample; it needs many (1 kHz is usual)")
    if time_columns:
        t = body[:, time_columns[0]]
        if not np.isfinite(t).all():
            raise SignalError("the sEMG time column holds NaN or inf")
        steps = np.diff(t)
        if np.any(steps <= 0):
            j = int(np.argmax(steps <= 0)) + 1
            raise SignalError(f"sEMG times must increase, but row {j + 1} has t = {t[j]:g} after {t[j - 1]:g}")
        step = float(np.median(steps))
        # Longer steps are gaps (samples that never arrived, e.g. a live stream that stalled): kept as
        # they are, the chain runs over the samples in order. Shorter ones mean an uneven rate.
        if np.any(steps < 0.5 * step):
            j = int(np.argmax(steps < 0.5 * step)) + 1
            raise SignalError(
                f"the sEMG samples are not evenly spaced in time (row {j + 1} comes {steps[j - 1]:.3g} s after the "
                f"previous one, at a rate of {1 / step:.6g} Hz); resample the recording to a fixed rate"
            )
        rate = float(np.round(1.0 / step, 6))  # the rate as written, without rounding noise
        check_times(t, "sEMG")
        if not rate <= MAX_SEMG_RATE_HZ:  # checked here, where the message can name the times
            raise SignalError(
                f"the sEMG samples are {step:.3g} s apart, a rate of {1 / step:.3g} Hz; sEMG rates are at most "
                f"{MAX_SEMG_RATE_HZ:g} Hz (1000 Hz is usual): is the t column in seconds?"
            )
    else:
        if rate_hz is None:
            raise MissingRateError("the sEMG file has no t column; give its sampling rate [Hz]")
        rate = float(rate_hz)
        if not np.isfinite(rate) or not 0 < rate <= MAX_SEMG_RATE_HZ:
            raise InvalidParameterError(
                f"the sEMG rate must be a finite number in (0, {MAX_SEMG_RATE_HZ:g}] Hz, got {rate_hz:g} Hz"
            )
        t = np.arange(body.shape[0]) / rate
    return SemgRecording(t, body[:, channels], rate, [names[k] for k in channels], timed=bool(time_columns))


def read_semg(path: str | os.PathLike, rate_hz: float | None = None) -> SemgRecording:
    """Read an sEMG CSV file."""
    return parse_semg_csv(read_text(path, "an sEMG recording"), rate_hz)


def semg_csv(t: np.ndarray, signal: np.ndarray, exact: bool = False) -> str:
    """The sEMG CSV text (t, ch1..chN) of a recording, at 6 significant digits.

    Args:
        t: Shape (n,), sample times [s].
        signal: Shape (n, channels), raw values.
        exact: write t and the values to 17 significant digits instead, so that a live take's timestamps
            and samples read back bit for bit whatever the stream's format (9 digits round-trip a float32
            but not a double64 stream's samples: the replay then differed from the live stiffness by 2e-9).
            Integer and short values stay short (``%g`` drops trailing zeros).
    """
    columns = {"t": t} | {f"ch{k + 1}": signal[:, k] for k in range(signal.shape[1])}
    digits = ["%.17g"] * (1 + signal.shape[1]) if exact else ["%.10g"] + ["%.6g"] * signal.shape[1]
    return csv_text(columns, digits)


def parse_calibration_json(text: str, where: str = "the calibration") -> Calibration:
    """A calibration from its JSON text."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise InvalidParameterError(f"{where} is not valid JSON: {error.msg} at line {error.lineno}") from None
    return Calibration.from_dict(data, where)


def read_calibration(path: str | os.PathLike) -> Calibration:
    """Read a calibration JSON file."""
    return parse_calibration_json(read_text(path, "a calibration"), str(path))
