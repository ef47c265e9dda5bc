"""Paper 000's spline experiments beyond Table III: the pick-and-place example (Sec. III-C,
Figs. 4-7), the three constraint types (Sec. III-B) and the two-way welding path (Fig. 16).
"""

from __future__ import annotations

import time

import numpy as np

from app.metrics import approximation_error
from app.splines import (
    BSpline,
    ConstraintType,
    FitCache,
    OptimizationConfig,
    SampleConstraints,
    TrajectoryOptimizer,
    paper_control_points,
    solve_constrained,
)

__all__ = ["PICK_LAMBDA", "PICK_SAMPLES", "constraint_types", "pick_and_place", "pick_and_place_input", "two_way"]

PICK_SAMPLES = 145  # paper 000 Sec. III-C: "the original trajectory (which is composed of 145 points)"
PICK_LAMBDA = 0.01  # "The resulting trajectory, obtained with lambda = 0.01"


def pick_and_place_input(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Our stand-in for the paper's pick-and-place input (its data is not published).

    A pick at (0.45, -0.25, 0.10), a lift over an obstacle 0.15 m high between y = -0.08 and
    0.08, a place at (0.45, 0.25, 0.10); the hand's wobble (6 mm, five waves) and a 12 mm
    involuntary movement over the obstacle stand for the "unwanted phenomena" of Fig. 6.

    Returns:
        u: Shape (145,), in [0, 1].
        points: Shape (145, 3) [m].
        tolerance: Shape (145,) [m]: 4 mm at the pick and the place, 8 mm over the obstacle
            (its clearance), 30 mm in free space.
    """
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 1.0, PICK_SAMPLES)
    y = -0.25 + 0.5 * (u - np.sin(2 * np.pi * u) / (2 * np.pi))  # slow at both ends
    z = 0.10 + 0.17 * np.sin(np.pi * u) ** 2
    points = np.c_[np.full_like(u, 0.45), y, z]
    points[:, 0] += 0.006 * np.sin(10 * np.pi * u)
    points[:, 2] += 0.012 * np.exp(-0.5 * ((u - 0.55) / 0.03) ** 2)
    points += rng.normal(0.0, 0.001, points.shape)
    tolerance = np.full_like(u, 0.030)
    tolerance[np.abs(points[:, 1]) < 0.08] = 0.008
    tolerance[(u < 0.08) | (u > 0.92)] = 0.004
    return u, points, tolerance


def _norms(spline: BSpline, u: np.ndarray) -> tuple[float, float]:
    return (
        float(np.mean(np.linalg.norm(spline.evaluate(u, 1), axis=1))),
        float(np.mean(np.linalg.norm(spline.evaluate(u, 2), axis=1))),
    )


def pick_and_place() -> tuple[dict, dict]:
    """Alg. 1 from N = 3 on the pick-and-place input, lambda = 0.01, ball constraints; and Fig. 5's J1 sweep."""
    u, points, tolerance = pick_and_place_input()
    cache = FitCache(u, points, np.ones(len(u)))
    constraints = SampleConstraints(tolerance, ConstraintType.BALL)
    search = paper_control_points(cache, constraints, lambda j: f"sample {j}, rho {tolerance[j]:.3g} m", 3)
    problem = cache.problem(search.n_control_points)
    solution = solve_constrained(problem, PICK_LAMBDA, constraints, warm_start=search.control_points)
    splines = {
        "approximating": BSpline(search.control_points),
        "smoothing": BSpline(problem.solve(PICK_LAMBDA)),
        "constrained": BSpline(solution.control_points),
    }
    measured: dict = {"n_samples": len(u), "N": search.n_control_points - 1, "lambda": PICK_LAMBDA}
    for name, spline in splines.items():
        fitted = spline.evaluate(u)
        first, second = _norms(spline, u)
        measured[name] = {
            "J1": approximation_error(fitted, points),
            "J2": spline.roughness(),
            "max_violation_ratio": float(np.max(np.linalg.norm(fitted - points, axis=1) / tolerance)),
            "mean_first_derivative": first,
            "mean_second_derivative": second,
        }
    first = np.gradient(points, u, axis=0)
    measured["input"] = {
        "mean_first_derivative": float(np.mean(np.linalg.norm(first, axis=1))),
        "mean_second_derivative": float(np.mean(np.linalg.norm(np.gradient(first, u, axis=0), axis=1))),
    }
    counts = list(range(4, len(u) + 1))
    j1 = []
    for count in counts:
        deviations = cache.deviations(count)
        j1.append(float(np.sum(deviations**2)) if deviations is not None else None)
    valid = [v for v in j1 if v is not None]
    measured["j1_against_n"] = {
        "n_control_points": counts,
        "J1": j1,
        "rises": sum(1 for a, b in zip(valid, valid[1:], strict=False) if b > a),
    }
    series = {"u": u, "points": points, "tolerance": tolerance}
    series |= {
        name: (spline.evaluate(u), spline.evaluate(u, 1), spline.evaluate(u, 2)) for name, spline in splines.items()
    }
    series["input_derivatives"] = (first, np.gradient(first, u, axis=0))
    return measured, series


def constraint_types(demo, config: OptimizationConfig, done=None) -> dict:
    """Sec. III-B: ball, box and cylinder on the demonstration at the paper's settings.

    The time is the constrained solve's (Alg. 1's second stage: the fits that the first stage
    caches do not enter it), each type with a fresh optimizer.

    Args:
        demo: the demonstration.
        config: the paper's settings; its constraint type is taken from ``done`` if given.
        done: the SplineResult of ``config`` already computed (not solved again).
    """
    out = {}
    if done is not None:
        out[done.constraint.value] = _constraint_entry(done, done.solve_seconds + done.search_seconds)
    for kind in (ConstraintType.BALL, ConstraintType.BOX, ConstraintType.CYLINDER):
        if kind.value in out:
            continue
        run_config = OptimizationConfig(rho_min=config.rho_min, rho_max=config.rho_max, lam=config.lam, constraint=kind)
        start = time.perf_counter()
        position = TrajectoryOptimizer().optimize(demo, run_config).position
        out[kind.value] = _constraint_entry(position, time.perf_counter() - start)
    return {kind: out[kind] for kind in ("ball", "box", "cylinder")}


def _constraint_entry(position, total_seconds: float) -> dict:
    return {
        "J1": position.J1,
        "J2": position.J2,
        "n_control_points": position.spline.n_control_points,
        "solve_seconds": position.solve_seconds,
        "total_seconds": total_seconds,
        "max_violation_ratio": position.max_violation_ratio,
    }


TURN_M = 0.02  # [m] the legs are compared away from their turns: farther than this from both ends


def _leg_gap(path: np.ndarray, outbound: slice, back: slice, ends: tuple[np.ndarray, np.ndarray]) -> float:
    """Mean distance from each point of the return leg to the nearest point of the outbound leg [m],
    over the return leg's points farther than TURN_M from both ends of the excursion."""
    a, b = path[outbound], path[back]
    away = np.all([np.linalg.norm(b - end, axis=1) > TURN_M for end in ends], axis=0)
    distances = np.linalg.norm(b[away][:, None, :] - a[None, ::2, :], axis=2)
    return float(np.mean(distances.min(axis=1)))


def two_way(demo, optimized: np.ndarray, waypoints: dict) -> dict:
    """Fig. 16: how far the return leg of each excursion lies from its outbound leg.

    The legs are split at the samples nearest the welding points and at the sample nearest home
    between them, and compared away from the turns (TURN_M from home and from the welding point),
    where the spline rounds the corner between two legs. Our synthetic hand goes out and back along
    one planned line, so what differs between its legs is the tremor and the involuntary jerks.
    """
    q = demo.position
    home, left, right = (np.asarray(waypoints[k]) for k in ("home", "left", "right"))
    at_left = int(np.argmin(np.linalg.norm(q - left, axis=1)))
    at_right = int(np.argmin(np.linalg.norm(q - right, axis=1)))
    between = slice(at_left, at_right)
    at_home = at_left + int(np.argmin(np.linalg.norm(q[between] - home, axis=1)))
    legs = {
        "left": (slice(0, at_left + 1), slice(at_left, at_home + 1)),
        "right": (slice(at_home, at_right + 1), slice(at_right, len(q))),
    }
    out = {}
    for side, (outbound, back) in legs.items():
        ends = (home, left if side == "left" else right)
        out[side] = {
            "demonstrated_gap_m": _leg_gap(q, outbound, back, ends),
            "optimized_gap_m": _leg_gap(optimized, outbound, back, ends),
        }
    out["split_samples"] = [at_left, at_home, at_right]
    return out
