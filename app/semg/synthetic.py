"""Synthetic forearm sEMG that behaves like an 8-channel armband (for samples and tests).

Four antagonist pairs (flexor, extensor) co-contract with the hand stiffness: each channel is
band-limited noise (about 20-450 Hz) whose amplitude follows the co-contraction profile, plus a
small reciprocal flexion-extension component that cancels in the pair's sum. On top come 50 Hz
mains hum, slow baseline wander and occasional motion artefacts, which the processing chain must
remove. Everything is seeded; the recordings made with it are labelled synthetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from app.semg.filters import DEFAULT_MAINS_HZ

__all__ = ["SyntheticSemg", "calibration_recording", "semg_for_stiffness"]


@dataclass(frozen=True)
class SyntheticSemg:
    """A synthetic recording and its ground truth.

    Attributes:
        t: Shape (n,), time [s].
        signal: Shape (n, channels), raw sEMG [uV].
        stiffness: Shape (n,), the co-contraction profile that generated it, in [0, 1].
        contractions: the planted maximum contractions, [[t_start, t_end], ...] [s] (calibration).
    """

    t: np.ndarray
    signal: np.ndarray
    stiffness: np.ndarray
    contractions: list[list[float]]


def semg_for_stiffness(
    t: np.ndarray,
    stiffness: np.ndarray,
    seed: int = 0,
    channels: int = 8,
    mains_hz: float = DEFAULT_MAINS_HZ,
    artefacts_per_minute: float = 2.0,
) -> SyntheticSemg:
    """Raw sEMG whose co-contraction follows ``stiffness`` at the (uniform) times ``t``.

    Args:
        t: Shape (n,), uniform sample times [s] (1 kHz for the paper's armband).
        stiffness: Shape (n,), sigma in [0, 1].
        seed: random seed.
        channels: number of channels (pairs are formed from consecutive channels).
        mains_hz: frequency of the mains hum.
        artefacts_per_minute: rate of motion artefacts.
    """
    rng = np.random.default_rng(seed)
    n = len(t)
    rate = 1.0 / float(np.median(np.diff(t)))
    band = scipy.signal.butter(4, [20.0, min(450.0, 0.45 * rate)], "bandpass", fs=rate, output="sos")
    noise = scipy.signal.sosfilt(band, rng.normal(size=(n + 2000, channels)), axis=0)[2000:]
    noise /= noise.std(axis=0)
    gains = rng.uniform(40.0, 120.0, channels)  # uV RMS at maximum contraction, per electrode
    floor = 0.03  # resting activity relative to maximum
    # Reciprocal flexion/extension: opposite in the two channels of a pair, slow.
    reciprocal = scipy.signal.sosfilt(scipy.signal.butter(2, 0.5, fs=rate, output="sos"), rng.normal(size=n))
    reciprocal = 0.15 * reciprocal / (np.abs(reciprocal).max() + 1e-12)
    sigma = np.clip(stiffness, 0.0, 1.0)
    signal = np.empty((n, channels))
    for c in range(channels):
        sign = 1.0 if c % 2 == 0 else -1.0
        activation = np.clip(floor + (1 - floor) * sigma + sign * reciprocal * (1 - sigma), 0.0, 1.2)
        signal[:, c] = gains[c] * activation * noise[:, c]
    # Mains hum, baseline wander and motion artefacts (removed by notch and high-pass).
    phase = rng.uniform(0, 2 * np.pi, channels)
    signal += rng.uniform(5.0, 20.0, channels) * np.sin(2 * np.pi * mains_hz * t[:, None] + phase)
    for c in range(channels):
        f = rng.uniform(0.1, 0.5)
        signal[:, c] += rng.uniform(50.0, 200.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6))
    n_artefacts = rng.poisson(artefacts_per_minute * (t[-1] - t[0]) / 60.0)
    for start in rng.uniform(t[0], t[-1], n_artefacts):
        bump = np.where(t >= start, np.exp(-(t - start) / 0.08) * np.sin(2 * np.pi * 3.0 * (t - start)), 0.0)
        signal += rng.uniform(100.0, 400.0) * bump[:, None] * rng.uniform(0.3, 1.0, channels)
    return SyntheticSemg(t, signal, sigma, [])


def calibration_recording(seed: int = 0, rate: float = 1000.0, channels: int = 8, count: int = 3) -> SyntheticSemg:
    """An MVC calibration: rest, then ``count`` full contractions of 2-3 s with rests between (Fig. 2)."""
    rng = np.random.default_rng(seed + 1000)
    windows, cursor = [], 2.0
    for _ in range(count):
        duration = rng.uniform(2.0, 3.0)
        windows.append([cursor, cursor + duration])
        cursor += duration + rng.uniform(2.5, 3.5)
    t = np.arange(0.0, cursor + 1.0, 1.0 / rate)
    profile = np.full(len(t), 0.05)
    for start, end in windows:
        rise = np.clip((t - start) / 0.05, 0, 1) * np.clip((end - t) / 0.05, 0, 1)
        profile = np.maximum(profile, rise * rng.uniform(0.95, 1.0))
    recording = semg_for_stiffness(t, profile, seed=seed, channels=channels, artefacts_per_minute=0.0)
    return SyntheticSemg(t, recording.signal, profile, windows)
