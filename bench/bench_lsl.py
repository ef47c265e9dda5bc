"""Benchmark of live sEMG over LSL (issue 12): latency from a sample's LSL timestamp to its stiffness.

    python bench/bench_lsl.py [--seconds 10] [--chunk-ms 10]

A separate process streams the shipped obstacle-course sEMG (8 channels, 1 kHz) in real time in
chunks of ``--chunk-ms`` (as an armband's driver does), on this machine only (machine-scope LSL).
This process connects a :class:`app.lsl.LiveSemg` with the shipped calibration and records, for
every chunk, ``local_clock()`` when the chunk's stiffness is available to the application minus the
LSL timestamp (time-corrected) of the chunk's newest sample. That is the delay beyond the RMS
window's own (which is part of the signal, not of the transport). Goal: p95 <= 30 ms.

The baseline, run first in the same process, is a bare pylsl inlet pulling the same stream with no
processing: the transport's own latency. Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from app.lsl import LiveSemg, StreamSelector, lsl, set_scope

ROOT = Path(__file__).resolve().parent.parent
PLAYER = """
import sys
from app.lsl import set_scope, stream_file
from app.io import read_semg
set_scope("machine")
rec = read_semg(sys.argv[1])
stream_file(rec.t, rec.signal, loop=True, name=sys.argv[2], chunk_s=float(sys.argv[3]))
"""


def percentiles(values_s: list[float]) -> str:
    ms = 1e3 * np.asarray(values_s)
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return f"p50 {p50:6.2f} ms  p95 {p95:6.2f} ms  p99 {p99:6.2f} ms  max {ms.max():6.2f} ms  ({len(ms)} chunks)"


def bare_inlet(name: str, seconds: float) -> list[float]:
    pylsl = lsl()
    info = pylsl.resolve_bypred(f"name='{name}'", 1, 5.0)[0]
    inlet = pylsl.StreamInlet(info, recover=False, processing_flags=pylsl.proc_clocksync)
    inlet.open_stream(5.0)
    latencies = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        _, t = inlet.pull_chunk(timeout=0.05, max_samples=4096, min_samples=1, as_numpy=True)
        if len(t):
            latencies.append(pylsl.local_clock() - t[-1])
    return latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--chunk-ms", type=float, default=10.0)
    args = parser.parse_args()
    set_scope("machine")
    from app.semg import calibrate
    from app.io import read_semg

    mvc = read_semg(ROOT / "recordings" / "mvc_calibration_synthetic_semg.csv")
    calibration = calibrate(mvc.signal, mvc.rate_hz).calibration
    name = f"BenchEMG-{time.time_ns()}"
    player = subprocess.Popen(
        [
            sys.executable,
            "-c",
            PLAYER,
            str(ROOT / "recordings" / "obstacle_course_synthetic_semg.csv"),
            name,
            str(args.chunk_ms / 1e3),
        ],
        cwd=ROOT,
        stderr=subprocess.DEVNULL,
    )
    try:
        baseline = bare_inlet(name, args.seconds / 2)
        live = LiveSemg(StreamSelector(type="EMG", name=name), calibration)
        latencies: list[float] = []
        clock = lsl().local_clock
        live.add_listener(lambda t, sigma, env: latencies.append(clock() - t[-1]))
        time.sleep(args.seconds)
        status = live.status()
        live.close()
    finally:
        player.terminate()
        player.wait(5)
    skip = max(1, len(latencies) // 50)  # the first chunks carry the connection's backlog
    print(f"LSL live sEMG, 8 ch at 1 kHz, pushed in {args.chunk_ms:g} ms chunks, {args.seconds:g} s")
    print(f"  transport only (bare pylsl inlet): {percentiles(baseline[skip:])}")
    print(f"  LiveSemg, stiffness available:     {percentiles(latencies[skip:])}   goal p95 <= 30 ms")
    print(f"  {status.samples} samples, {status.gaps} gaps, {status.dropped} dropped, state {status.state}")


if __name__ == "__main__":
    main()
