"""Benchmark of the sEMG chain (issue 3): offline and streaming processing.

    python bench/bench_semg.py

A 60 s, 8-channel, 1 kHz synthetic recording is processed whole (goal: <= 60 ms, 1,000x real time)
and streamed in 10 ms chunks (goal: <= 1 ms per chunk). The baseline run in the same process is a
straightforward implementation: scipy filtering of the whole recording and a moving RMS by
convolution. Figures are printed, never asserted.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import scipy.signal

from app.semg import EmgChain, EmgChainConfig, envelope, semg_for_stiffness


def baseline(signal: np.ndarray, config: EmgChainConfig) -> np.ndarray:
    filtered = scipy.signal.sosfilt(config.sos(), signal, axis=0)
    window = np.ones(config.window_samples) / config.window_samples
    return np.sqrt(np.apply_along_axis(lambda c: np.convolve(c, window)[: len(c)], 0, filtered**2))


def main() -> None:
    rate = 1000.0
    t = np.arange(0, 60.0, 1 / rate)
    stiffness = 0.5 + 0.4 * np.sin(2 * np.pi * 0.05 * t)
    signal = semg_for_stiffness(t, stiffness, seed=0).signal
    config = EmgChainConfig(rate_hz=rate)

    runs = []
    for _ in range(7):
        start = time.perf_counter()
        env = envelope(signal, config)
        runs.append(time.perf_counter() - start)
    offline = statistics.median(runs)
    start = time.perf_counter()
    ref = baseline(signal, config)
    base = time.perf_counter() - start
    print("Offline, 60 s x 8 channels at 1 kHz")
    print(
        f"  chain: {offline * 1e3:.1f} ms ({60.0 / offline:.0f}x real time); "
        f"baseline (convolution RMS): {base * 1e3:.1f} ms; ratio {base / offline:.1f}x; "
        f"max difference {np.abs(env[200:] - ref[200:]).max():.2e}"
    )

    chain = EmgChain(config, signal.shape[1])
    chunk = int(0.010 * rate)
    per_chunk = []
    for first in range(0, len(signal), chunk):
        start = time.perf_counter()
        chain.process(signal[first : first + chunk])
        per_chunk.append(time.perf_counter() - start)
    per_chunk = np.array(per_chunk) * 1e3
    print("Streaming in 10 ms chunks (8 channels)")
    print(
        f"  per chunk: median {np.median(per_chunk):.3f} ms, p99 {np.percentile(per_chunk, 99):.3f} ms, "
        f"max {per_chunk.max():.3f} ms; chunk period 10 ms -> {10.0 / np.median(per_chunk):.0f}x real time"
    )


if __name__ == "__main__":
    main()
