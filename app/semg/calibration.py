"""Maximum voluntary contraction (MVC) calibration and hand stiffness, paper 000 eq. (1)-(2).

The user stiffens the hand at maximum three times (Fig. 2). The contractions are found on the
summed mean-square envelope; e_max is the largest sum over channels of the RMS envelopes inside
them (eq. 2). Stiffness is then sigma = sum_i e_i / e_max, clipped to [0, 1] (eq. 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError, SignalError
from app.semg.filters import EmgChainConfig, envelope

__all__ = ["Calibration", "CalibrationResult", "calibrate", "stiffness", "stiffness_at"]

_MIN_CONTRACTION_S = 0.5  # shorter bursts above threshold (artefacts) are not contractions
_MIN_CONTRAST = 25.0  # a maximum contraction has at least 5x the resting amplitude (25x power)
_MERGE_GAP_S = 0.25  # dips shorter than this inside a contraction do not split it
_EXPECTED = 3  # the protocol asks for three contractions


@dataclass(frozen=True)
class Calibration:
    """The calibration JSON of docs/formats.md.

    Attributes:
        e_max: max over time of sum_i e_i inside the contractions (eq. 2), in the envelope's unit.
        channels: number of sEMG channels.
        rate_hz: sampling rate of the calibration recording [Hz].
        windows: the detected contractions, [[t_start, t_end], ...] [s].
        mains_hz: the notch frequency used.
    """

    e_max: float
    channels: int
    rate_hz: float
    windows: list[list[float]]
    mains_hz: float = 50.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.e_max) or self.e_max <= 0:
            raise InvalidParameterError(f"e_max must be a finite number > 0, got {self.e_max}")
        if int(self.channels) != self.channels or self.channels < 1:
            raise InvalidParameterError(f"channels must be an integer >= 1, got {self.channels}")
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0:
            raise InvalidParameterError(f"rate_hz must be > 0, got {self.rate_hz}")

    def to_dict(self) -> dict:
        return {
            "e_max": self.e_max,
            "channels": self.channels,
            "rate_hz": self.rate_hz,
            "windows": self.windows,
            "mains_hz": self.mains_hz,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Calibration:
        """Build from parsed JSON, with a clear message for missing or wrong fields."""
        if not isinstance(data, dict):
            raise InvalidParameterError("a calibration must be a JSON object with e_max, channels, rate_hz, windows")
        missing = [k for k in ("e_max", "channels", "rate_hz") if k not in data]
        if missing:
            raise InvalidParameterError(f"the calibration is missing {', '.join(missing)}")
        try:
            return cls(
                e_max=float(data["e_max"]),
                channels=int(data["channels"]),
                rate_hz=float(data["rate_hz"]),
                windows=[[float(a), float(b)] for a, b in data.get("windows", [])],
                mains_hz=float(data.get("mains_hz", 50.0)),
            )
        except (TypeError, ValueError) as error:
            raise InvalidParameterError(f"the calibration has a field of the wrong type: {error}") from None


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


def calibrate(signal: np.ndarray, rate_hz: float, mains_hz: float = 50.0) -> CalibrationResult:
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
