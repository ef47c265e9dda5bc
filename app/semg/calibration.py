"""Maximum voluntary contraction (MVC) calibration and hand stiffness, paper 000 eq. (1)-(2).

The user stiffens the hand at maximum three times (Fig. 2). The contractions are found on the
summed mean-square envelope; e_max is the largest sum over channels of the RMS envelopes inside
them (eq. 2). Stiffness is then sigma = sum_i e_i / e_max, clipped to [0, 1] (eq. 1).
"""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError, SignalError
from app.parameters import ParameterSpec
from app.semg.filters import (
    DEFAULT_MAINS_HZ,
    MAINS_HZ,
    MAX_SEMG_RATE_HZ,
    EmgChainConfig,
    check_notch_rate,
    envelope,
)

__all__ = ["MAX_CHANNELS", "Calibration", "CalibrationResult", "calibrate", "stiffness", "stiffness_at"]

_MIN_CONTRACTION_S = 0.5  # shorter bursts above threshold (artefacts) are not contractions
_MIN_CONTRAST = 25.0  # a maximum contraction has at least 5x the resting amplitude (25x power)
_MERGE_GAP_S = 0.25  # dips shorter than this inside a contraction do not split it
_EXPECTED = 3  # the protocol asks for three contractions


MAX_CHANNELS = 1024  # no armband has more; bigger counts are typing mistakes
_NUMBERS = {
    "e_max": ParameterSpec("e_max", 1.0, "the largest summed envelope inside the contractions", low=0.0, low_open=True),
    "channels": ParameterSpec("channels", 8, "the number of sEMG channels", low=1, high=MAX_CHANNELS),
    "rate_hz": ParameterSpec(  # the notch's least rate at 50 Hz mains (check_notch_rate asks more at 60 Hz)
        "rate_hz", 1000.0, "the rate of the calibration recording", unit="Hz", low=2.1 * MAINS_HZ[0], low_open=True
    ),
}


def _shown(value) -> str:
    """A JSON value as a message shows it: ``the string "eight"``, ``a list [1, 2]``, ``null``."""
    text = json.dumps(value, default=repr)
    text = text if len(text) <= 40 else text[:37] + "..."
    if isinstance(value, str):
        return f"the string {text}"
    if isinstance(value, (list, tuple)):
        return f"a list {text}"
    if isinstance(value, dict):
        return f"an object {text}"
    return text


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _window(k: int, pair) -> list[float]:
    """windows[k] as [t_start, t_end], or a message saying what a window is."""
    ok = isinstance(pair, (list, tuple)) and len(pair) == 2 and all(_is_number(v) and math.isfinite(v) for v in pair)
    if not ok or not pair[0] < pair[1]:
        raise InvalidParameterError(
            f"windows[{k}] must be a pair [t_start, t_end] of finite numbers in s with t_start < t_end, "
            f"got {_shown(pair)}"
        )
    return [float(pair[0]), float(pair[1])]


@dataclass(frozen=True)
class Calibration:
    """The calibration JSON of docs/formats.md.

    Attributes:
        e_max: max over time of sum_i e_i inside the contractions (eq. 2), in the envelope's unit; > 0.
        channels: number of sEMG channels, in [1, MAX_CHANNELS].
        rate_hz: sampling rate of the calibration recording [Hz], above 2.1 mains_hz (the notch needs it).
        windows: the detected contractions, [[t_start, t_end], ...] [s], t_start < t_end.
        mains_hz: the notch frequency used, 50 or 60 [Hz].

    Every field is checked on construction: a wrong type, NaN, a value out of range or a window that is
    not a pair is refused with a message naming the field, what it holds and what is valid.
    """

    e_max: float
    channels: int
    rate_hz: float
    windows: list[list[float]]
    mains_hz: float = DEFAULT_MAINS_HZ

    def __post_init__(self) -> None:
        for name, spec in _NUMBERS.items():
            value = getattr(self, name)
            if not _is_number(value):
                raise InvalidParameterError(f"{name} must be {spec.kind()} {spec.range_text()}, got {_shown(value)}")
            spec.check(value)
            object.__setattr__(self, name, int(value) if spec.whole else float(value))
        if not _is_number(self.mains_hz) or float(self.mains_hz) not in MAINS_HZ:
            raise InvalidParameterError(f"mains_hz must be 50 or 60 [Hz], got {_shown(self.mains_hz)}")
        object.__setattr__(self, "mains_hz", float(self.mains_hz))
        if self.rate_hz > MAX_SEMG_RATE_HZ:  # its own message: the range above is the notch's
            raise InvalidParameterError(
                f"rate_hz must be at most {MAX_SEMG_RATE_HZ:g} Hz (the highest sEMG rate), got {self.rate_hz:g} Hz"
            )
        try:
            check_notch_rate(self.rate_hz, self.mains_hz)  # the recording went through the notch at this rate
        except InvalidParameterError as error:
            raise InvalidParameterError(f"rate_hz: {error}") from None
        if not isinstance(self.windows, (list, tuple)):
            raise InvalidParameterError(
                f"windows must be a list of [t_start, t_end] pairs in s, got {_shown(self.windows)}"
            )
        object.__setattr__(self, "windows", [_window(k, pair) for k, pair in enumerate(self.windows)])

    def to_dict(self) -> dict:
        return {
            "e_max": self.e_max,
            "channels": self.channels,
            "rate_hz": self.rate_hz,
            "windows": self.windows,
            "mains_hz": self.mains_hz,
        }

    @classmethod
    def from_dict(cls, data: dict, where: str = "the calibration") -> Calibration:
        """Build from parsed JSON, with a clear message for missing or wrong fields.

        Args:
            data: the parsed JSON.
            where: how messages name it (the file's path).
        """
        fields = "e_max, channels, rate_hz, windows and mains_hz (docs/formats.md)"
        if not isinstance(data, dict):
            raise InvalidParameterError(f"{where} must be a JSON object with {fields}, got {_shown(data)}")
        missing = [k for k in ("e_max", "channels", "rate_hz") if k not in data]
        if missing:
            raise InvalidParameterError(f"{where} is missing {', '.join(missing)}; a calibration has {fields}")
        try:
            return cls(
                e_max=data["e_max"],
                channels=data["channels"],
                rate_hz=data["rate_hz"],
                windows=data.get("windows", []),
                mains_hz=data.get("mains_hz", DEFAULT_MAINS_HZ),
            )
        except InvalidParameterError as error:
            raise InvalidParameterError(f"{where}: {error}") from None


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration and what the user should know about it.

    Attributes:
        calibration: the calibration.
        warnings: human-readable warnings (e.g. not three contractions).
        envelope_sum: Shape (n,), sum_i e_i over the recording (for the contraction plot).
        t: Shape (n,), its times [s].
    """

    calibration: Calibration
    warnings: list[str]
    envelope_sum: np.ndarray
    t: np.ndarray


def _check_signal(signal: np.ndarray, rate_hz: float) -> None:
    if signal.ndim != 2 or signal.shape[1] < 1:
        raise SignalError(f"an sEMG recording must have shape (samples, channels), got {signal.shape}")
    if signal.shape[0] < 2:
        raise SignalError(f"an sEMG recording needs more than {signal.shape[0]} sample(s)")
    if not np.isfinite(signal).all():
        row = int(np.argmax(~np.isfinite(signal).all(axis=1)))
        raise SignalError(f"the sEMG signal holds NaN or inf (first at sample {row})")
    spread = np.ptp(signal, axis=0)
    if np.all(spread <= 1e-12 * max(1.0, float(np.max(np.abs(signal))))):
        raise SignalError("the sEMG signal is flat on every channel: is the armband connected?")
    # Saturation: a channel that sits at its extreme values for a sizeable share of samples.
    for channel in range(signal.shape[1]):
        x = signal[:, channel]
        at_rail = np.mean((x >= x.max() - 1e-12 * spread[channel]) | (x <= x.min() + 1e-12 * spread[channel]))
        if spread[channel] > 0 and at_rail > 0.01:
            raise SignalError(
                f"channel {channel + 1} is saturated ({100 * at_rail:.1f}% of samples at its limits); "
                "lower the amplifier gain and record again"
            )


def calibrate(signal: np.ndarray, rate_hz: float, mains_hz: float = DEFAULT_MAINS_HZ) -> CalibrationResult:
    """MVC calibration from a recording in which the hand is stiffened (three times).

    Args:
        signal: Shape (n, channels), raw sEMG.
        rate_hz: its sampling rate [Hz].
        mains_hz: 50 or 60.

    Raises:
        SignalError: empty, NaN, flat or saturated signal, or no contraction found.
    """
    signal = np.asarray(signal, dtype=float)
    config = EmgChainConfig(rate_hz=rate_hz, mains_hz=mains_hz)  # refuses rates too low for sEMG first
    _check_signal(signal, rate_hz)
    # e_max normalizes live (causal) envelopes too: take it from the causal envelope, whose plateau
    # inside a contraction is the one a live stream reaches; the detection below re-centres it.
    env = envelope(signal, config, alignment="causal")
    total = env.sum(axis=1)
    t = np.arange(signal.shape[0]) / rate_hz
    windows = _contractions(env, config)
    if not windows:
        raise SignalError(
            "no maximum voluntary contraction found: stiffen the hand fully for 1-3 s, three times, "
            "with rests in between"
        )
    warnings = []
    if len(windows) != _EXPECTED:
        warnings.append(
            f"found {len(windows)} contractions where the protocol asks for {_EXPECTED}; e_max uses all of them"
        )
    inside = np.zeros(len(t), dtype=bool)
    for start, end in windows:
        inside |= (t >= start) & (t <= end)
    e_max = float(total[inside].max())  # eq. (2)
    rounded = [[round(float(a), 4), round(float(b), 4)] for a, b in windows]
    calibration = Calibration(e_max, signal.shape[1], float(rate_hz), rounded, float(mains_hz))
    return CalibrationResult(calibration, warnings, total, t)


def _contractions(env: np.ndarray, config: EmgChainConfig) -> list[tuple[float, float]]:
    """Contraction windows on the centred summed mean-square envelope, thresholded half-way."""
    rate = config.rate_hz
    power = np.sum(env * env, axis=1)
    # The causal window lags by half its length: re-centre it so that the edges are unbiased.
    shift = config.window_samples // 2
    power = np.r_[power[shift:], np.full(shift, power[-1])]
    rest, peak = np.percentile(power, [10, 99.5])
    if peak <= _MIN_CONTRAST * rest or peak <= 0:
        return []
    above = power > rest + 0.5 * (peak - rest)
    edges = np.flatnonzero(np.diff(np.r_[0, above.astype(int), 0]))
    segments = list(zip(edges[::2], edges[1::2], strict=True))
    merged: list[list[int]] = []
    for start, end in segments:
        if merged and start - merged[-1][1] < _MERGE_GAP_S * rate:
            merged[-1][1] = end
        else:
            merged.append([start, end])
    return [(s / rate, (e - 1) / rate) for s, e in merged if e - s >= _MIN_CONTRACTION_S * rate]


def stiffness(env: np.ndarray, e_max: float) -> np.ndarray:
    """sigma_k = sum_i e_i(k) / e_max, clipped to [0, 1] (eq. 1).

    Args:
        env: Shape (n, channels), RMS envelopes.
        e_max: from the calibration.
    """
    if not np.isfinite(e_max) or e_max <= 0:
        raise InvalidParameterError(f"e_max must be > 0, got {e_max}")
    return np.clip(np.sum(env, axis=1) / e_max, 0.0, 1.0)


def stiffness_at(t_semg: np.ndarray, sigma: np.ndarray, t_query: np.ndarray) -> np.ndarray:
    """Stiffness resampled at other times (e.g. a demonstration's samples) by linear interpolation.

    Raises:
        SignalError: the query times reach outside the sEMG recording (by more than one sample).
    """
    step = float(np.median(np.diff(t_semg))) if len(t_semg) > 1 else 0.0
    if t_query.min() < t_semg[0] - step or t_query.max() > t_semg[-1] + step:
        raise SignalError(
            f"the demonstration spans {t_query.min():.3f}-{t_query.max():.3f} s but the sEMG recording only "
            f"{t_semg[0]:.3f}-{t_semg[-1]:.3f} s; record sEMG for the whole demonstration"
        )
    return np.interp(t_query, t_semg, sigma)
