"""Paper 001 reproduced in simulation: center reaching (Fig. 5), target following (Fig. 6,
Table I) and the LQT's reaching profile (Fig. 3).

Runs are independent, so they go to a small process pool; each returns its log and its report
from :func:`app.fixture.run_scenario`.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from app.fixture import (
    TARGET_SPEED,
    TREMOR_M,
    LqtConfig,
    MinimumJerkLqtPhase,
    TargetFollowingUser,
    center_reaching_path,
    run_scenario,
    scenario_lqt,
    target_following_path,
)
from app.metrics import force_angle_rate, force_magnitude_rate, moving_average

__all__ = ["CENTER_METHODS", "TARGET_METHODS", "run_paper_001"]

CENTER_METHODS = ("gn", "lqt", "vm")
TARGET_METHODS = ("gn", "lqt", "vm", "gc")
FIG3_C2 = (2.0, 0.14, 0.02)


def _run(task: tuple) -> tuple[tuple, object, dict]:
    scenario, method, duration, seed, tremor = task
    speed = TARGET_SPEED if scenario == "target-following" else None
    log, report, _ = run_scenario(scenario, method, duration=duration, seed=seed, tremor=tremor, speed=speed)
    return task, log, report


def _mean_reports(reports: list[dict]) -> dict:
    out = {}
    for key in reports[0]:
        values = np.array([r[key] for r in reports], dtype=float)
        finite = values[np.isfinite(values)]
        out[key] = float(finite.mean()) if finite.size else None
    out["runs"] = len(reports)
    return out


FORCE_WINDOW = 20  # samples (20 ms at 1 kHz) the force is smoothed over before its rates and figures


def _near_eds_rates(log, path, dt: float, threshold: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """d|F|/dt and d angle(F)/dt of the smoothed force where the margin of eq. (8) < threshold."""
    window = FORCE_WINDOW
    force = moving_average(log.force, window)
    mu, _, second = path.frame(log.s)
    margin = 1.0 - np.einsum("ij,ij->i", log.x - mu, second)
    near = (margin < threshold)[window - 1 : window - 1 + len(force) - 1]
    magnitude, angle = force_magnitude_rate(force, dt)[near], force_angle_rate(force, dt)[near]
    return magnitude[np.isfinite(magnitude)], angle[np.isfinite(angle)]


def _fig3(quick: bool) -> dict:
    """LQT phase velocity from rest toward a still hand 0.15 m ahead, for several c2 (Fig. 3)."""
    path = center_reaching_path()
    target = path.position(0.15)
    steps = 1000 if quick else 2500
    out = {"t": (np.arange(steps) * 0.001).tolist()}
    for c2 in FIG3_C2:
        law = MinimumJerkLqtPhase(path, 0.001, LqtConfig(c2=c2))
        law.reset(0.0)
        s_dot = np.array([law.step(target, np.zeros(3)).s_dot for _ in range(steps)])
        out[f"{c2:g}"] = {
            "s_dot": s_dot,
            "min_over_peak": float(s_dot.min() / s_dot.max()),
        }
    return out


def _weights(config: LqtConfig) -> dict:
    return {name: getattr(config, name) for name in ("c1", "c2", "c3", "r", "window", "max_iterations")}


def run_paper_001(quick: bool = False, workers: int | None = None) -> tuple[dict, dict]:
    """Run paper 001's two experiments for every phase law, and Fig. 3's reaching profiles.

    Args:
        quick: short runs and one simulated user instead of several.
        workers: processes for the runs (default: up to 2).

    Returns:
        (measured numbers, JSON-ready; logs and arrays for the figures).
    """
    # Target following at the paper's speed over the whole path (quick: its first part).
    full_target = target_following_path().length / TARGET_SPEED
    center_duration, target_duration = (4.0, 4.0) if quick else (12.0, round(full_target, 1))
    center_seeds = (0,) if quick else (0, 1, 2)  # paper: three users
    target_seeds = (0,) if quick else (0, 1)
    tasks = [("center-reaching", m, center_duration, seed, TREMOR_M) for m in CENTER_METHODS for seed in center_seeds]
    tasks += [("target-following", m, target_duration, seed, TREMOR_M) for m in TARGET_METHODS for seed in target_seeds]
    tasks += [("target-following", m, target_duration, 0, 0.0) for m in TARGET_METHODS]
    tasks.sort(key=lambda task: (task[1] != "lqt", -task[2]))  # the long LQT runs first
    workers = workers or min(2, os.cpu_count() or 1)
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_run, tasks))
    else:
        results = [_run(task) for task in tasks]
    by_task = {task: (log, report) for task, log, report in results}

    center_path = center_reaching_path()
    measured: dict = {
        "settings": {
            "center_reaching": _weights(scenario_lqt("center-reaching")),
            "target_following": _weights(scenario_lqt("target-following")),
            "tremor_m": TREMOR_M,
            "center_duration_s": center_duration,
            "target_duration_s": target_duration,
            "center_users": len(center_seeds),
            "target_users": len(target_seeds),
            "target_speed_m_s": TARGET_SPEED,
            "reaction_s": TargetFollowingUser(path=None).reaction,
            "target_path_length_m": target_following_path().length,
        }
    }
    series: dict = {"center": {}, "target": {}, "center_rates": {}}
    center = {}
    for method in CENTER_METHODS:
        reports, magnitudes, angles = [], [], []
        for seed in center_seeds:
            log, report = by_task[("center-reaching", method, center_duration, seed, TREMOR_M)]
            reports.append(report)
            magnitude, angle = _near_eds_rates(log, center_path, 0.001)
            magnitudes.append(magnitude)
            angles.append(angle)
            if seed == 0:
                series["center"][method] = log
        center[method] = _mean_reports(reports)
        pooled_angle, pooled_magnitude = np.concatenate(angles), np.concatenate(magnitudes)
        center[method]["pooled_force_angle_rate_median_near_eds"] = float(np.median(pooled_angle))
        center[method]["pooled_force_angle_rate_p95_near_eds"] = float(np.percentile(pooled_angle, 95))
        center[method]["pooled_force_rate_median_near_eds"] = float(np.median(pooled_magnitude))
        series["center_rates"][method] = (pooled_magnitude, pooled_angle)
    measured["center_reaching"] = center
    measured["center_reaching"]["osculating_center"] = center_path.osculating_center(0.5 * center_path.length).tolist()

    target = {}
    for method in TARGET_METHODS:
        with_tremor = [by_task[("target-following", method, target_duration, s, TREMOR_M)][1] for s in target_seeds]
        target[method] = {
            "with_tremor": _mean_reports(with_tremor),
            "without_tremor": by_task[("target-following", method, target_duration, 0, 0.0)][1],
        }
        series["target"][method] = by_task[("target-following", method, target_duration, 0, TREMOR_M)][0]
    measured["target_following"] = target
    fig3 = _fig3(quick)
    series["fig3"] = fig3
    measured["fig3"] = {k: {"min_over_peak": v["min_over_peak"]} for k, v in fig3.items() if k != "t"}
    return measured, series
