"""Paper 000 reproduced on the shipped obstacle-course demonstration (Sec. V-A, VI-B, VI-D).

The obstacle course is the sample on which the tolerance tube shapes the spline at the paper's
settings (recordings/README.md): without the constraints the smoothing spline would leave the
tube at most samples, so Table III's constrained rows differ from the smoothing row. Every figure
comes from the project's public functions: the optimizer (Alg. 1 and the constrained smoothing
B-spline), the metrics, the sEMG chain and the simulated Panda's execution.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.metrics import approximation_error, finite_difference_derivatives, jerk_mav_mhav
from app.reproduce.execution_runs import run_table1
from app.reproduce.spline_experiments import constraint_types, pick_and_place, two_way
from app.semg import calibrate, stiffness_at, stiffness_from_semg
from app.splines import (
    BSpline,
    OptimizationConfig,
    SampleConstraints,
    SplineFitProblem,
    TrajectoryOptimizer,
    cylinder_frames,
    solve_constrained,
)

__all__ = ["DEMONSTRATION", "STIFFNESS_LEVELS", "mhav_as_printed", "recordings_read", "run_paper_000"]

DEMONSTRATION = "obstacle_course_synthetic"
ORIENTATION_DEMONSTRATION = "tilted_welding_synthetic"
# The task's three requested accuracy levels (Sec. V-A): minimum, intermediate, highest.
STIFFNESS_LEVELS = (("minimum", 0.0, 0.25), ("intermediate", 0.25, 0.75), ("highest", 0.75, 1.0 + 1e-9))
# Table III's constrained rows by their tolerance scale.
SCALE_KEYS = {1.0: "constrained_rho", 0.5: "constrained_half_rho", 2.0: "constrained_double_rho"}
RHO_SCALES_FULL = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
RHO_SCALES_QUICK = (0.5, 1.0, 2.0)


def recordings_read(recordings: Path) -> list[Path]:
    """Every sample file the paper 000 runs read."""
    return [
        recordings / f"{DEMONSTRATION}.csv",
        recordings / f"{DEMONSTRATION}_semg.csv",
        recordings / f"{DEMONSTRATION}_semg_truth.csv",
        recordings / "mvc_calibration_synthetic_semg.csv",
        recordings / f"{ORIENTATION_DEMONSTRATION}.csv",
    ]


def _read(recordings: Path):
    from app.io import read_demonstration, read_semg

    demo = read_demonstration(recordings / f"{DEMONSTRATION}.csv")
    semg = read_semg(recordings / f"{DEMONSTRATION}_semg.csv")
    truth = np.loadtxt(recordings / f"{DEMONSTRATION}_semg_truth.csv", delimiter=",", skiprows=1)
    mvc = read_semg(recordings / "mvc_calibration_synthetic_semg.csv")
    return demo, semg, truth, mvc


def _scaled(config: OptimizationConfig, scale: float) -> OptimizationConfig:
    return OptimizationConfig(rho_min=config.rho_min * scale, rho_max=config.rho_max * scale, lam=config.lam)


def _j1_j2(spline: BSpline, u: np.ndarray, points: np.ndarray) -> dict[str, float]:
    return {"J1": approximation_error(spline.evaluate(u), points), "J2": spline.roughness()}


def mhav_as_printed(jerk: np.ndarray) -> float:
    """MHAV as paper 000 Sec. VI-D defines it: the mean of the rectified jerk values "that are greater
    than 1.5 times the interquartile range" (of those values); 0 if none is.

    :func:`app.metrics.jerk_mav_mhav` reads the definition as the Tukey fence (Q3 + 1.5 IQR), which
    a smooth spline's jerk never crosses; both are reported.

    Args:
        jerk: Shape (n,) or (n, d).
    """
    values = np.abs(jerk) if np.ndim(jerk) == 1 else np.linalg.norm(jerk, axis=1)
    q1, q3 = np.percentile(values, [25, 75])
    high = values[values > 1.5 * (q3 - q1)]
    return float(high.mean()) if high.size else 0.0


def _jerk_by_level(demo, spline: BSpline) -> dict:
    _, _, jerk_raw = finite_difference_derivatives(demo.t, demo.position)
    jerk_opt = spline.evaluate(demo.u, 3) / demo.duration**3
    out = {}
    levels = (*STIFFNESS_LEVELS, ("all", -1.0, 2.0))
    for name, low, high in levels:
        mask = (demo.stiffness >= low) & (demo.stiffness < high)
        entry = {"samples": int(mask.sum())}
        for which, jerk in (("demonstration", jerk_raw[mask]), ("optimized", jerk_opt[mask])):
            mav, mhav = jerk_mav_mhav(jerk)
            entry[which] = {"mav": mav, "mhav": mhav, "mhav_printed": mhav_as_printed(jerk)}
        out[name] = entry
    return out


def _table3_at_one_n(demo, config: OptimizationConfig, n_control_points: int) -> dict:
    """Table III with every spline on the same N + 1 (the count Alg. 1 needs for rho*/2).

    With one basis for all five rows, only lambda and the tolerance differ between them, which is
    the comparison the paper's Table III draws.
    """
    u, q = demo.u, demo.position
    problem = SplineFitProblem(u, q, np.ones(len(u)), n_control_points)
    frames = cylinder_frames(q)
    warm = problem.solve(0.0)
    out = {
        "approximated": _j1_j2(BSpline(warm), u, q),
        "smoothing": _j1_j2(BSpline(problem.solve(config.lam)), u, q),
    }
    for scale in (1.0, 0.5, 2.0):
        tolerance = demo.position_tolerance(_scaled(config, scale))
        constraints = SampleConstraints(tolerance, config.constraint, frames)
        solution = solve_constrained(problem, config.lam, constraints, warm_start=warm)
        entry = _j1_j2(BSpline(solution.control_points), u, q)
        entry["max_violation_ratio"] = solution.max_violation_ratio
        out[SCALE_KEYS[scale]] = entry
    for entry in out.values():
        entry["n_control_points"] = n_control_points
    return out


def _path_length(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def _orientation(recordings: Path, optimizer: TrajectoryOptimizer) -> tuple[dict, dict]:
    """Paper 000 Sec. V-B (Fig. 16-17): the tilted welding demonstration, position and orientation.

    The orientation is compared as rotation vectors relative to the optimizer's reference (the
    coordinates its box constraint bounds by 0.1-1 degree), computed here with scipy.
    """
    from scipy.spatial.transform import Rotation

    from app.io import read_demonstration
    from app.synthetic import TILTED_WELDING_POINTS

    demo = read_demonstration(recordings / f"{ORIENTATION_DEMONSTRATION}.csv")
    result = optimizer.optimize(demo)
    channel = result.orientation.result
    reference = Rotation.from_quat(result.orientation.reference[[1, 2, 3, 0]])
    demonstrated = (reference.inv() * Rotation.from_quat(demo.quaternion[:, [1, 2, 3, 0]])).as_rotvec()
    optimized = channel.spline.evaluate(demo.u)
    _, _, jerk_raw = finite_difference_derivatives(demo.t, demonstrated)
    jerk_opt = channel.spline.evaluate(demo.u, 3) / demo.duration**3
    position = result.position.spline.evaluate(demo.u)
    measured = {
        "n_samples": demo.n_samples,
        "n_control_points": channel.spline.n_control_points,
        "max_violation_ratio": channel.max_violation_ratio,
        "position_max_violation_ratio": result.position.max_violation_ratio,
        "position_n_control_points": result.position.spline.n_control_points,
        "max_deviation_deg": float(np.degrees(np.max(np.abs(optimized - demonstrated)))),
        "angular_jerk_mav_demonstration": jerk_mav_mhav(jerk_raw)[0],
        "angular_jerk_mav_optimized": jerk_mav_mhav(jerk_opt)[0],
        "two_way": two_way(demo, position, TILTED_WELDING_POINTS),
    }
    series = {
        "u": demo.u,
        "demonstrated": demonstrated,
        "optimized": optimized,
        "tolerance": channel.tolerance,
        "position": demo.position,
        "position_optimized": position,
        "split": measured["two_way"]["split_samples"],
    }
    return measured, series


def run_paper_000(recordings: Path, quick: bool = False) -> tuple[dict, dict]:
    """Run every paper 000 experiment that a simulation can address.

    Args:
        recordings: the folder of the shipped samples.
        quick: fewer tolerance levels in the N + 1 sweep.

    Returns:
        (measured numbers, JSON-ready; arrays for the figures).
    """
    demo, semg, truth, mvc = _read(recordings)
    config = OptimizationConfig()  # paper 000 Sec. V-A: rho 5-25 mm, lambda 1e-5, cylinders
    optimizer = TrajectoryOptimizer()
    result = optimizer.optimize(demo, config)
    position = result.position
    u, q = demo.u, demo.position
    measured: dict = {
        "demonstration": DEMONSTRATION,
        "n_samples": demo.n_samples,
        "duration_s": demo.duration,
        "rate_hz": float(1.0 / np.median(np.diff(demo.t))),
        "config": {
            "rho_min": config.rho_min,
            "rho_max": config.rho_max,
            "lambda": config.lam,
            "constraint": config.constraint.value,
        },
    }

    # Table II: peak and mean of speed and acceleration; and the path lengths (Sec. VI-B).
    motion = result.motion_metrics()
    optimized = position.spline.evaluate(u)
    measured["table2"] = {
        "original": motion["demonstration"] | {"path_length_m": _path_length(q)},
        "optimized": motion["optimized"]
        | {"path_length_m": _path_length(position.spline.evaluate(np.linspace(0, 1, 20 * len(u))))},
    }

    # Table III: J1 and J2 of the five splines (the constrained ones at rho*, rho*/2, 2 rho*).
    table3 = {
        "approximated": _j1_j2(position.approximating, u, q)
        | {"n_control_points": position.approximating.n_control_points},
        "smoothing": _j1_j2(position.smoothing, u, q) | {"n_control_points": position.smoothing.n_control_points},
    }
    constrained = {1.0: result}
    for scale in (0.5, 2.0):
        constrained[scale] = optimizer.optimize(demo, _scaled(config, scale))
    for scale, run in constrained.items():
        entry = _j1_j2(run.position.spline, u, q)
        entry["n_control_points"] = run.position.spline.n_control_points
        entry["max_violation_ratio"] = run.position.max_violation_ratio
        table3[SCALE_KEYS[scale]] = entry
    measured["table3"] = table3
    measured["table3_one_n"] = _table3_at_one_n(demo, config, constrained[0.5].position.spline.n_control_points)

    # N + 1 against the tolerance scale (Alg. 1's count): our own sweep, the paper gives none.
    scales = RHO_SCALES_QUICK if quick else RHO_SCALES_FULL
    sweep = {
        scale: (constrained[scale] if scale in constrained else optimizer.optimize(demo, _scaled(config, scale)))
        for scale in scales
    }
    measured["control_points"] = {
        "rho_scale": list(scales),
        "rho_min_m": [config.rho_min * s for s in scales],
        "rho_max_m": [config.rho_max * s for s in scales],
        "n_control_points": [sweep[s].position.spline.n_control_points for s in scales],
        "J2": [sweep[s].position.J2 for s in scales],
    }
    measured["constraint_types"] = constraint_types(demo, config, done=position)
    measured["pick_and_place"], pick_series = pick_and_place()
    measured["orientation"], orientation_series = _orientation(recordings, optimizer)

    # Sec. VI-D: jerk MAV and MHAV per requested stiffness level, demonstrated and optimized.
    measured["jerk"] = _jerk_by_level(demo, position.spline)

    # Fig. 10 / 12: stiffness from the sEMG (calibrated on the MVC recording) and the tolerance.
    calibration = calibrate(mvc.signal, mvc.rate_hz).calibration
    sigma_semg = stiffness_at(semg.t, stiffness_from_semg(semg.signal, semg.rate_hz, calibration), demo.t)
    sigma_truth = np.interp(demo.t, truth[:, 0], truth[:, 1])
    deviation = np.linalg.norm(optimized - q, axis=1)
    measured["stiffness"] = {
        "semg_rms_error": float(np.sqrt(np.mean((sigma_semg - sigma_truth) ** 2))),
        "semg_correlation": float(np.corrcoef(sigma_semg, sigma_truth)[0, 1]),
        "max_violation_ratio": position.max_violation_ratio,
        "max_deviation_m": float(deviation.max()),
        "max_deviation_over_rho": float(np.max(deviation / position.tolerance)),
        "constraint": position.constraint.value,
    }

    # Table I: the raw and the optimized trajectory executed on the simulated Panda.
    columns = result.sample()
    measured["table1"], execution = run_table1(
        demo.t, demo.position, demo.quaternion, np.c_[columns["x"], columns["y"], columns["z"]]
    )

    series = {
        "t": demo.t,
        "position": q,
        "optimized": optimized,
        "approximating": position.approximating.evaluate(u),
        "smoothing": position.smoothing.evaluate(u),
        "stiffness": demo.stiffness,
        "stiffness_semg": sigma_semg,
        "stiffness_truth": sigma_truth,
        "tolerance": position.tolerance,
        "deviation": deviation,
        "speed": (
            np.linalg.norm(finite_difference_derivatives(demo.t, q, 1)[0], axis=1),
            np.linalg.norm(position.spline.evaluate(u, 1), axis=1) / demo.duration,
        ),
        "orientation": orientation_series,
        "pick_and_place": pick_series,
        **execution,
    }
    return measured, series
