"""How much the tolerance tube shapes the optimized spline on the shipped sample recordings.

    python bench/sample_figures.py [--recordings DIR] [--samples NAME ...]

For each sample demonstration, with its stiffness taken from its sEMG through the shipped MVC
calibration (as the studio does: Studio.demonstration) and with the demonstration's own stiffness
column, at the default optimization settings (OptimizationConfig(): rho 5-25 mm, lambda 1e-5,
cylinder constraint), prints:

1. at tolerance: the share of samples whose deviation / rho_j >= 0.999, with constraint = ball
   (and with the default constraint);
2. J2 ratio: the constrained spline's J2 over the unconstrained smoothing spline's J2 at the same N
   and lambda (paper 000 Table III shows 6.6x), with the default constraint (and ball);
3. rho_min shift: the largest distance between the constrained splines at rho_min = 5 mm and at
   rho_min = 3 mm over a dense grid of u (default constraint, each at its own N as the studio finds
   it) [mm]; and, to show that the tube and not only N moves it, the same with both solved at one N
   (Alg. 1's N for 3 mm, ball constraint).

Goals: >= 2 %, >= 2x, >= 1 mm. Core only (no GUI, web or robot imports); figures are printed, never
asserted.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.io import read_demonstration, read_semg
from app.semg import calibrate, semg_stiffness_for_demonstration
from app.splines import (
    BSpline,
    ConstraintType,
    OptimizationConfig,
    SplineFitProblem,
    TrajectoryOptimizer,
    solve_constrained,
)

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ("obstacle_course_synthetic", "tilted_welding_synthetic")
AT_TOLERANCE = 0.999
DENSE = 20_001


def figures(demo, optimizer: TrajectoryOptimizer) -> dict:
    default = OptimizationConfig()
    ball = replace(default, constraint="ball")
    tighter = replace(default, rho_min=0.003)
    out = {}
    for name, config in (("default", default), ("ball", ball)):
        result = optimizer.optimize(demo, config).position
        smoothing_j2 = result.smoothing.roughness()
        out[name] = {
            "at_tolerance": float(np.mean(result.ratios >= AT_TOLERANCE)),
            "j2_ratio": result.J2 / smoothing_j2 if smoothing_j2 > 0 else float("nan"),
            "n": result.spline.n_control_points,
            "status": result.status,
            "feasible": result.feasible,
        }
        if name == "default":
            spline5 = result.spline
    spline3 = optimizer.optimize(demo, tighter).position.spline
    u = np.linspace(0.0, 1.0, DENSE)
    out["shift_mm"] = 1e3 * float(np.max(np.linalg.norm(spline5.evaluate(u) - spline3.evaluate(u), axis=1)))
    # Both tolerances at one N: Alg. 1's N for rho_min = 3 mm (ball), feasible for 5 mm too.
    n = optimizer.optimize(demo, replace(tighter, constraint="ball")).position.spline.n_control_points
    problem = SplineFitProblem(demo.u, demo.position, demo.weights, n)
    warm = problem.solve(0.0)
    at_one_n = [
        BSpline(
            solve_constrained(
                problem, default.lam, demo.position_tolerance(c), ConstraintType.BALL, None, warm
            ).control_points
        )
        for c in (default, tighter)
    ]
    out["shift_same_n_mm"] = 1e3 * float(
        np.max(np.linalg.norm(at_one_n[0].evaluate(u) - at_one_n[1].evaluate(u), axis=1))
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=Path, default=ROOT / "recordings")
    parser.add_argument("--samples", nargs="*", default=list(SAMPLES))
    args = parser.parse_args()
    mvc = read_semg(args.recordings / "mvc_calibration_synthetic_semg.csv")
    calibration = calibrate(mvc.signal, mvc.rate_hz).calibration
    optimizer = TrajectoryOptimizer()
    print(f"default settings: {OptimizationConfig()}")
    print("goals: at tolerance (ball) >= 2 %, J2 / J2 smoothing >= 2x, rho_min 5 -> 3 mm moves the spline >= 1 mm")
    header = f"{'sample':<28}{'stiffness':<11}{'at tol ball':>12}{'at tol def':>12}{'J2x def':>9}{'J2x ball':>10}"
    header += f"{'shift mm':>10}{'at one N':>10}{'N def':>7}{'N ball':>7}{'s':>6}  status (default)"
    print(header)
    for name in args.samples:
        demo = read_demonstration(args.recordings / f"{name}.csv")
        semg_path = args.recordings / f"{name}_semg.csv"
        variants = [("column", demo)]
        if semg_path.exists():
            variants.insert(0, ("sEMG", semg_stiffness_for_demonstration(demo, read_semg(semg_path), calibration)))
        for label, variant in variants:
            start = time.perf_counter()
            f = figures(variant, optimizer)
            seconds = time.perf_counter() - start
            d, b = f["default"], f["ball"]
            print(
                f"{name:<28}{label:<11}{100 * b['at_tolerance']:>11.2f}%{100 * d['at_tolerance']:>11.2f}%"
                f"{d['j2_ratio']:>9.2f}{b['j2_ratio']:>10.2f}{f['shift_mm']:>10.2f}{f['shift_same_n_mm']:>10.2f}{d['n']:>7}{b['n']:>7}"
                f"{seconds:>6.1f}  {d['status'][:60]}"
            )


if __name__ == "__main__":
    main()
