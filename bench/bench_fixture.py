"""Benchmark of the virtual-fixture phase laws (issue 5): cost of one control step.

    python bench/bench_fixture.py [--window 50]

Each law runs the simulated target-following experiment at 1 kHz (the Panda's control rate) and
the per-step wall time of the phase update is printed (median, 99th percentile, max), with the
LQT also at other window lengths. Goals: LQT <= 1 ms at the 99th percentile with T_W >= 50;
GN and VM <= 50 us. The baseline in the same process is a dense-matrix LQT step written
straight from eq. (16) (stacked J and S_u, no structure), as the planning prototype did.
Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from app.fixture import LqtConfig, MinimumJerkLqtPhase, make_phase_law, run_guidance, target_following_path
from app.fixture.simulate import TargetFollowingUser


def dense_lqt_step(law: MinimumJerkLqtPhase, x: np.ndarray, x_dot: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Eq. (16) with the full stacked matrices: J (7T x 3T), S_u (3T x T-1), Q (7T x 7T).

    Same start state, same path evaluation (``path.frame``) and same stopping rule as the
    structured step, so the two do the same work and must return the same command sequence.
    """
    cfg = law.config
    T = cfg.window
    Su = law._Su.reshape(3 * T, T - 1)
    Q = np.diag(np.tile([cfg.c1] * 3 + [cfg.c2] * 3 + [cfg.c3], T))
    u = np.zeros(T - 1)
    for _ in range(cfg.max_iterations):
        states = (law._Ss @ state + law._Su @ u).reshape(T, 3)
        s, s_dot = states[:, 0], states[:, 1]
        mu, d1, d2 = law.path.frame(s)
        f = np.c_[x - mu, x_dot - d1 * s_dot[:, None], states[:, 2]].ravel()
        J = np.zeros((7 * T, 3 * T))
        for t in range(T):
            J[7 * t : 7 * t + 3, 3 * t] = -d1[t]
            J[7 * t + 3 : 7 * t + 6, 3 * t] = -d2[t] * s_dot[t]
            J[7 * t + 3 : 7 * t + 6, 3 * t + 1] = -d1[t]
            J[7 * t + 6, 3 * t + 2] = 1.0
        JS = J @ Su
        delta = np.linalg.solve(JS.T @ Q @ JS + cfg.r * np.eye(T - 1), -JS.T @ Q @ f - cfg.r * u)
        u = u + delta
        if np.linalg.norm(delta) < cfg.delta_min:
            break
    return u


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    path = target_following_path()
    print(f"Target following on a {path.length:.2f} m figure-eight, {args.duration:.0f} s at 1 kHz")
    print(f"{'law':>14} {'median us':>10} {'p99 us':>9} {'max us':>9}")
    for method, window in (("gn", None), ("vm", None), ("lqt", 20), ("lqt", 50), ("lqt", 100)):
        lqt = LqtConfig(c2=0.14, window=window) if window else None  # paper 001, target following
        law = make_phase_law(method, path, 0.001, lqt)
        user = TargetFollowingUser(path=path, speed=path.length / args.duration)
        log = run_guidance(path, law, user, args.duration)
        times = log.seconds_per_step * 1e6
        label = method if window is None else f"{method} T_W={window}"
        print(f"{label:>14} {np.median(times):>10.1f} {np.percentile(times, 99):>9.1f} {times.max():>9.1f}")
    law = MinimumJerkLqtPhase(path, 0.001, LqtConfig(c2=0.14, window=50))
    x, x_dot = path.position(0.3), np.array([0.05, 0.0, 0.0])
    dense, structured = [], []
    for _ in range(50):
        law.reset(0.3)
        state = law._state.copy()
        start = time.perf_counter()
        u_dense = dense_lqt_step(law, x, x_dot, state)
        dense.append(time.perf_counter() - start)
        start = time.perf_counter()
        law.step(x, x_dot)
        structured.append(time.perf_counter() - start)
    law.reset(0.3)
    u_dense = dense_lqt_step(law, x, x_dot, law._state.copy())
    law.step(x, x_dot)
    # After its step the law keeps u[1:] (shifted for the warm start): compare those commands.
    agreement = np.max(np.abs(u_dense[1:] - law._u[:-1])) / max(np.max(np.abs(u_dense)), 1e-300)
    print(
        f"LQT T_W=50, one step from the same cold start: structured {np.median(structured) * 1e6:.0f} us, "
        f"dense eq. (16) {np.median(dense) * 1e6:.0f} us, ratio {np.median(dense) / np.median(structured):.1f}x "
        f"(same command sequence to {agreement:.1e} relative)"
    )


if __name__ == "__main__":
    main()
