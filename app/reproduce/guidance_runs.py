"""Paper 001 reproduced in simulation: center reaching (Fig. 5), target following (Fig. 6,
Table I) and the LQT's reaching profile toward a still target (Fig. 3).

Runs are independent, so they go to a process pool (``submit_paper_001``) while the caller does
other work, and ``collect_paper_001`` gathers them; each returns its log and its report from
:func:`app.fixture.run_scenario`.
"""

from __future__ import annotations

from concurrent.futures import Executor, Future

import numpy as np

from app.fixture import (
    TARGET_SPEED,
    TREMOR_M,
    LqtConfig,
    TargetFollowingUser,
    center_reaching_path,
    run_scenario,
    scenario_lqt,
    target_following_path,
)
from app.metrics import force_angle_rate, force_magnitude_rate, moving_average
from app.reproduce.convexity import convexity_at_osculating_centre

__all__ = ["CENTER_METHODS", "FIG3_C2", "FORCE_WINDOW", "TARGET_METHODS", "collect_paper_001", "submit_paper_001"]

CENTER_METHODS = ("gn", "lqt", "vm")
TARGET_METHODS = ("gn", "lqt", "vm", "gc")
FIG3_C2 = (2.0, 0.14, 0.02)  # Fig. 3's sweep: over-damped, the paper's target-following value, under-damped
FORCE_WINDOW = 20  # samples (20 ms at 1 kHz) the force is smoothed over before its rates and figures
STARTUP_S = 3.0  # [s] the LQT's start-up from rest, left out of the after-start-up figures (a quarter of short runs)


def _run(task: tuple) -> tuple[tuple, object, dict]:
    scenario, method, duration, seed, tremor, c2 = task
    speed = TARGET_SPEED if scenario == "target-following" else None
    lqt = LqtConfig(c2=c2) if c2 is not None else None
    kwargs = {"speed": speed} if speed is not None else {}
    log, report, _ = run_scenario(scenario, method, duration=duration, seed=seed, tremor=tremor, lqt=lqt, **kwargs)
    return task, log, report


def _mean_reports(reports: list[dict]) -> dict:
    out = {}
    for key in reports[0]:
        if not all(r[key] is None or isinstance(r[key], (int, float)) for r in reports):
            out[key] = reports[0][key]  # a label, not a figure to average
            continue
        values = np.array([np.nan if r[key] is None else r[key] for r in reports], dtype=float)
        finite = values[np.isfinite(values)]
        out[key] = float(finite.mean()) if finite.size else None
    out["runs"] = len(reports)
    return out


def _near_eds_rates(log, path, dt: float, threshold: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """d|F|/dt and d angle(F)/dt of the smoothed force where the margin of eq. (8) < threshold."""
    window = FORCE_WINDOW
    force = moving_average(log.force, window)
    mu, _, second = path.frame(log.s)
    margin = 1.0 - np.einsum("ij,ij->i", log.x - mu, second)
    near = (margin < threshold)[window - 1 : window - 1 + len(force) - 1]
    magnitude, angle = force_magnitude_rate(force, dt)[near], force_angle_rate(force, dt)[near]
    return magnitude[np.isfinite(magnitude)], angle[np.isfinite(angle)]


def _vibration(log, path, dt: float, startup: float) -> dict:
    """RMS of s_ddot (the phase's acceleration, by differences of s_dot for every law alike) where
    the curve is most and least curved (top and bottom quartile of the curvature at s_t)."""
    s_ddot = np.gradient(log.s_dot, dt)
    kappa = path.curvature(log.s)
    after = log.t >= startup
    q1, q3 = np.percentile(kappa[after], [25, 75])
    high, low = after & (kappa >= q3), after & (kappa <= q1)
    return {
        "s_ddot_rms_high_curvature": float(np.sqrt(np.mean(s_ddot[high] ** 2))),
        "s_ddot_rms_low_curvature": float(np.sqrt(np.mean(s_ddot[low] ** 2))),
    }


def _force_after_startup(log, startup: float) -> float:
    force = moving_average(log.force, FORCE_WINDOW)
    t = log.t[FORCE_WINDOW - 1 :]
    return float(np.mean(np.linalg.norm(force[t >= startup], axis=1)))


def _weights(config: LqtConfig) -> dict:
    return {name: getattr(config, name) for name in ("c1", "c2", "c3", "r", "window", "max_iterations")}


def _tasks(quick: bool) -> tuple[list[tuple], dict]:
    full_target = target_following_path().length / TARGET_SPEED
    center_duration, target_duration = (4.0, 4.0) if quick else (12.0, round(full_target, 1))
    plan = {
        "center_duration": center_duration,
        "target_duration": target_duration,
        "center_seeds": (0,) if quick else (0, 1, 2),  # paper: three users
        "target_seeds": (0,) if quick else (0, 1),
        "startup": min(STARTUP_S, 0.25 * target_duration),
    }
    tasks = [
        ("center-reaching", m, center_duration, seed, TREMOR_M, None)
        for m in CENTER_METHODS
        for seed in plan["center_seeds"]
    ]
    tasks += [
        ("target-following", m, target_duration, seed, TREMOR_M, None)
        for m in TARGET_METHODS
        for seed in plan["target_seeds"]
    ]
    tasks += [("target-following", m, target_duration, 0, 0.0, None) for m in TARGET_METHODS]
    tasks += [("still-target", "lqt", None, 0, 0.0, c2) for c2 in FIG3_C2]
    tasks.sort(key=lambda task: (task[1] != "lqt", -(task[2] or 0.0)))  # the long LQT runs first
    return tasks, plan


def submit_paper_001(pool: Executor, quick: bool = False) -> tuple[list[Future], dict]:
    """Start every paper 001 run on the pool; pass the result to :func:`collect_paper_001`."""
    tasks, plan = _tasks(quick)
    return [pool.submit(_run, task) for task in tasks], plan


def _center(by_task: dict, plan: dict) -> tuple[dict, dict, dict]:
    path = center_reaching_path()
    centre = path.osculating_center(0.5 * path.length)
    center, logs, rates = {}, {}, {}
    for method in CENTER_METHODS:
        reports, magnitudes, angles = [], [], []
        for seed in plan["center_seeds"]:
            log, report = by_task[("center-reaching", method, plan["center_duration"], seed, TREMOR_M, None)]
            reports.append(report)
            magnitude, angle = _near_eds_rates(log, path, 0.001)
            magnitudes.append(magnitude)
            angles.append(angle)
            if seed == 0:
                logs[method] = log
        center[method] = _mean_reports(reports)
        pooled_angle, pooled_magnitude = np.concatenate(angles), np.concatenate(magnitudes)
        center[method]["pooled_force_angle_rate_median_near_eds"] = float(np.median(pooled_angle))
        center[method]["pooled_force_angle_rate_p95_near_eds"] = float(np.percentile(pooled_angle, 95))
        center[method]["pooled_force_rate_median_near_eds"] = float(np.median(pooled_magnitude))
        rates[method] = (pooled_magnitude, pooled_angle)
    center["osculating_center"] = centre.tolist()
    center["radius_m"] = float(1.0 / path.curvature(np.array([0.5 * path.length]))[0])
    return center, logs, rates


def _target(by_task: dict, plan: dict) -> tuple[dict, dict]:
    path = target_following_path()
    target, logs = {}, {}
    duration = plan["target_duration"]
    for method in TARGET_METHODS:
        runs = [by_task[("target-following", method, duration, s, TREMOR_M, None)] for s in plan["target_seeds"]]
        still_log, still_report = by_task[("target-following", method, duration, 0, 0.0, None)]
        log = runs[0][0]
        target[method] = {
            "with_tremor": _mean_reports([report for _, report in runs]),
            "without_tremor": still_report,
            "force_mean_after_startup": _force_after_startup(log, plan["startup"]),
            "vibration_with_tremor": _vibration(log, path, 0.001, plan["startup"]),
            "vibration_without_tremor": _vibration(still_log, path, 0.001, plan["startup"]),
        }
        logs[method] = log
    return target, logs


def _fig3(by_task: dict) -> tuple[dict, dict]:
    measured, series = [], {}
    for c2 in FIG3_C2:
        log, report = by_task[("still-target", "lqt", None, 0, 0.0, c2)]
        keys = ("window", "c1", "c2", "c3", "settle_time_s", "velocity_min_over_peak")
        measured.append({"c2_requested": c2} | {key: report[key] for key in keys})
        series[f"{c2:g}"] = {"t": log.t, "s_dot": log.s_dot}
    return measured, series


def collect_paper_001(pending: tuple[list[Future], dict]) -> tuple[dict, dict]:
    """Gather the runs of :func:`submit_paper_001` into measured numbers (JSON-ready) and figure series."""
    futures, plan = pending
    by_task = {task: (log, report) for task, log, report in (f.result() for f in futures)}
    measured: dict = {
        "settings": {
            "center_reaching": _weights(scenario_lqt("center-reaching")),
            "target_following": _weights(scenario_lqt("target-following")),
            "tremor_m": TREMOR_M,
            "center_duration_s": plan["center_duration"],
            "target_duration_s": plan["target_duration"],
            "center_users": len(plan["center_seeds"]),
            "target_users": len(plan["target_seeds"]),
            "target_speed_m_s": TARGET_SPEED,
            "reaction_s": TargetFollowingUser(path=None).reaction,
            "target_path_length_m": target_following_path().length,
            "startup_s": plan["startup"],
        }
    }
    series: dict = {}
    measured["center_reaching"], series["center"], series["center_rates"] = _center(by_task, plan)
    measured["target_following"], series["target"] = _target(by_task, plan)
    measured["fig3"], series["fig3"] = _fig3(by_task)
    measured["convexity"], series["convexity"] = convexity_at_osculating_centre(target_following_path())
    return measured, series
