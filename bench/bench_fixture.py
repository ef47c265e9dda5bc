"""Benchmark of the virtual-fixture phase laws (issues 5 and 22): cost of one control step.

    python bench/bench_fixture.py [--duration 10] [--repeats 20]

Each law runs the simulated target-following experiment at 1 kHz (the Panda's control rate) and
the per-step wall time of the phase update is printed (median, 99th percentile, max): GN and VM,
and the LQT at T_W = 50, 100 and 200 (the default). Goal: LQT p99 <= 100 us at T_W = 200.
Beside each LQT line, the baseline in the same process: the dense eq. (16) step of
:func:`app.fixture.dense_lqt_commands` (stacked J, S_u, Q, a dense (T-1)x(T-1) solve per
iteration), timed from the same states, with the largest difference of the two command sequences
relative to their size. That difference is rounding in e = x - mu(s): where the run's phase tracks
the hand closely, |e| is small beside |mu| and the commands are conditioned accordingly (from
random states both solves agree to ~1e-15, tests/unit/test_lqt.py).
Last, the numba kernel's first-call cost: compiled in a fresh process with an empty cache, and
loaded from the cache. Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

# One BLAS thread: the fast step is single-threaded, and on a shared machine a threaded dense
# solve mostly measures the contention.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import numpy as np  # noqa: E402

from app.fixture import (  # noqa: E402
    LqtConfig,
    MinimumJerkLqtPhase,
    TargetFollowingUser,
    dense_lqt_commands,
    make_phase_law,
    run_guidance,
    target_following_path,
)

WINDOWS = (50, 100, 200)
_FIRST_CALL = """
import time, numpy as np
start = time.perf_counter()
from app.fixture import LqtConfig, MinimumJerkLqtPhase, center_reaching_path
path = center_reaching_path()
built = time.perf_counter()
law = MinimumJerkLqtPhase(path, 0.001, LqtConfig())
law.step(path.position(0.1), np.zeros(3))
print(time.perf_counter() - built)
"""


def _first_call_seconds(cache_dir: str | None) -> float:
    """Seconds to build an LQT law and run its first step in a new process (numba import included)."""
    env = dict(os.environ) | ({"NUMBA_CACHE_DIR": cache_dir} if cache_dir else {})
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def _dense_versus_fast(path, log, window: int, repeats: int) -> tuple[float, float, float]:
    """Median seconds of the dense and the fast step from states of a run, and their largest difference."""
    law = MinimumJerkLqtPhase(path, 0.001, LqtConfig(window=window))
    rng = np.random.default_rng(0)
    dense, fast, worst = [], [], 0.0
    for k in rng.choice(np.arange(window, len(log.t)), repeats, replace=False):
        state = np.array([log.s[k], log.s_dot[k], log.s_ddot[k]])
        x, x_dot = log.x[k], (log.x[k] - log.x[k - 1]) / 0.001
        u0 = np.zeros(window - 1)
        start = time.perf_counter()
        u_dense, _ = dense_lqt_commands(path, 0.001, law.config, state, x, x_dot, u0)
        dense.append(time.perf_counter() - start)
        start = time.perf_counter()
        u_fast, _ = law.solve_window(state, u0, x, x_dot)
        fast.append(time.perf_counter() - start)
        worst = max(worst, float(np.max(np.abs(u_fast - u_dense)) / max(np.max(np.abs(u_dense)), 1e-300)))
    return float(np.median(dense)), float(np.median(fast)), worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of target following per law")
    parser.add_argument("--repeats", type=int, default=20, help="dense eq. (16) steps per window")
    args = parser.parse_args()
    path = target_following_path()
    print(f"Target following on a {path.length:.2f} m figure-eight, {args.duration:.0f} s at 1 kHz (LQT: c2 = 0.14)")
    print(f"{'law':>12} {'median us':>10} {'p99 us':>9} {'max us':>9}   dense eq. (16), same states")
    for method, window in (("gn", None), ("vm", None), *(("lqt", w) for w in WINDOWS)):
        law = make_phase_law(method, path, 0.001, LqtConfig(window=window) if window else None)
        user = TargetFollowingUser(path=path, speed=path.length / args.duration)
        log = run_guidance(path, law, user, args.duration)
        times = log.seconds_per_step * 1e6
        label = method if window is None else f"{method} T_W={window}"
        line = f"{label:>12} {np.median(times):>10.1f} {np.percentile(times, 99):>9.1f} {times.max():>9.1f}"
        if window:
            dense, fast, worst = _dense_versus_fast(path, log, window, args.repeats)
            line += (
                f"   dense {dense * 1e6:>9.0f} us vs fast {fast * 1e6:.0f} us (cold start): {dense / fast:.0f}x, "
                f"commands agree to {worst:.1e} relative"
            )
        print(line)
    with tempfile.TemporaryDirectory() as empty:
        compiled = _first_call_seconds(empty)
    cached = _first_call_seconds(None)
    print(
        f"LQT first step in a new process (numba import included): {compiled:.2f} s compiling into an empty "
        f"cache, {cached:.2f} s from the cache"
    )


if __name__ == "__main__":
    main()
