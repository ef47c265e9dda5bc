"""Benchmark of the spline core (issue 2): minimum-N search, constrained solve, live re-runs.

    python bench/bench_splines.py [--sizes 1000 6000 57000] [--baseline-max 6000]

Realistic demonstrations (app.synthetic.obstacle_course: ~1.5 m of path with sharp corners,
8-12 Hz tremor of 1-3 mm, involuntary jerks of 4-8 mm with one inside a rho_min zone) at
100 Hz for 1,000 and 6,000 samples and at 1 kHz for 57,000 (the paper's 57.45 s demonstration).
For each constraint type it prints the N found, the search and solve times, the worst violation
ratio, and compares the second stage with a straightforward CasADi formulation (every sample a
constraint, IPOPT) solved in the same process at the sizes where that baseline finishes.
Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi
import numpy as np
import scipy.sparse as sp

from app.splines import (
    ConstraintType,
    Demonstration,
    FitCache,
    OptimizationConfig,
    TrajectoryOptimizer,
    cylinder_frames,
    minimum_control_points,
    solve_constrained,
    tolerance_from_stiffness,
    violation_ratios,
)
from app.synthetic import obstacle_course

LAM = 1e-5


def demonstration(n: int) -> Demonstration:
    duration = 57.45 if n > 20_000 else n / 100.0
    d = obstacle_course(n_samples=n, duration=duration, seed=0)
    return Demonstration(d.t, d.position, stiffness=d.stiffness)


def ipopt_baseline(problem, rho, kind, frames, warm):
    """Every sample a constraint, CasADi SX + IPOPT: (build seconds, solve seconds, objective)."""
    start = time.perf_counter()
    ni = problem.n_control_points - 2
    band, rhs = problem.interior_system(LAM)
    diagonals = [band[3 - k, k:] for k in range(4)]
    M = sp.diags(diagonals + diagonals[1:], [0, 1, 2, 3, -1, -2, -3], shape=(ni, ni)).tocsc()
    x = casadi.SX.sym("x", 3 * ni)
    X = casadi.reshape(x, ni, 3)
    M = M.tocsc()
    M.sort_indices()
    Md = casadi.DM(casadi.Sparsity(ni, ni, M.indptr.tolist(), M.indices.tolist()), M.data)
    objective = sum(
        casadi.dot(X[:, c], casadi.mtimes(Md, X[:, c])) - 2 * casadi.dot(casadi.DM(rhs[:, c]), X[:, c])
        for c in range(3)
    )
    design = problem.design[1:-1, 1:-1].tocsc()
    design.sort_indices()
    Bd = casadi.DM(
        casadi.Sparsity(design.shape[0], design.shape[1], design.indptr.tolist(), design.indices.tolist()), design.data
    )
    ends = np.zeros((problem.n_control_points, 3))
    ends[[0, -1]] = problem.end_points
    target = (problem.points - problem.evaluate(ends))[1:-1]
    E = casadi.mtimes(Bd, X) - casadi.DM(target)
    r = rho[1:-1]
    if kind is ConstraintType.BOX:
        g = casadi.vec(E)
        lbg, ubg = -np.tile(r, 3), np.tile(r, 3)
    elif kind is ConstraintType.BALL:
        g = casadi.sum2(E * E)
        lbg, ubg = -np.inf * np.ones(len(r)), r**2
    else:
        t, n_, b_ = (casadi.DM(frames[k, 1:-1]) for k in range(3))
        axial = casadi.sum2(E * t)
        radial = casadi.sum2(E * n_) ** 2 + casadi.sum2(E * b_) ** 2
        g = casadi.vertcat(axial, radial)
        lbg, ubg = np.r_[-r, -np.inf * np.ones(len(r))], np.r_[r, r**2]
    solver = casadi.nlpsol(
        "baseline",
        "ipopt",
        {"x": x, "f": objective, "g": g},
        {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"},
    )
    built = time.perf_counter()
    out = solver(x0=warm[1:-1].T.ravel(), lbg=lbg, ubg=ubg)
    solved = time.perf_counter()
    interior = np.asarray(out["x"]).reshape(3, ni).T
    control = np.vstack([problem.points[:1], interior, problem.points[-1:]])
    return built - start, solved - built, problem.cost(control, LAM)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 6000, 57000])
    parser.add_argument("--baseline-max", type=int, default=6000, help="largest n for the IPOPT baseline")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    print("Second stage and search per constraint type (lambda = 1e-5, rho 5-25 mm)")
    print("solve ms: median of repeated solves (the QP Hessian is kept per N and lambda, as in live re-runs);")
    print("1st solve: the first solve, which also builds it; speed-up = IPOPT solve / median solve")
    print(
        f"{'n':>6} {'type':>9} {'N+1':>5} {'search ms':>10} {'solve ms':>9} {'max ratio':>12} "
        f"{'1st solve':>9} {'ipopt build s':>13} {'ipopt solve s':>13} {'speed-up':>9} {'obj rel diff':>12}"
    )
    per_sample = {}
    for n in args.sizes:
        demo = demonstration(n)
        rho = tolerance_from_stiffness(demo.stiffness, 0.005, 0.025)
        for kind in ConstraintType:
            frames = cylinder_frames(demo.position) if kind is ConstraintType.CYLINDER else None
            cache = FitCache(demo.u, demo.position, np.ones(n))
            t0 = time.perf_counter()
            search = minimum_control_points(cache, lambda d, k=kind, f=frames, r=rho: violation_ratios(d, r, k, f), str)
            search_s = time.perf_counter() - t0
            problem = cache.problem(search.n_control_points)
            times, solution = [], None
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                solution = solve_constrained(problem, LAM, rho, kind, frames, search.control_points)
                times.append(time.perf_counter() - t0)
            solve_s = statistics.median(times)
            per_sample.setdefault(kind, []).append((n, search_s + solve_s))
            line = (
                f"{n:>6} {kind.value:>9} {search.n_control_points:>5} {search_s * 1e3:>10.1f} "
                f"{solve_s * 1e3:>9.2f} {solution.max_violation_ratio:>12.9f} {times[0] * 1e3:>9.2f}"
            )
            if n <= args.baseline_max:
                build_s, ipopt_s, objective = ipopt_baseline(problem, rho, kind, frames, search.control_points)
                diff = abs(objective - solution.objective) / solution.objective
                line += f" {build_s:>13.2f} {ipopt_s:>13.3f} {ipopt_s / solve_s:>8.0f}x {diff:>12.2e}"
            else:
                line += f" {'(not run: the DESIGN.md prototype needed 35 s to build, >5 min for cylinder)':>40}"
            print(line, flush=True)

    print("\nGrowth with n (search + solve, seconds per 1,000 samples)")
    for kind, rows in per_sample.items():
        print(f"  {kind.value:>9}: " + ", ".join(f"n={n}: {1e3 * s / n:.3f}" for n, s in rows))

    print("\nWhole pipeline (search + solve), the live-slider case and from scratch")
    for n in [s for s in args.sizes if s >= 6000]:
        demo = demonstration(n)
        for kind in ConstraintType:
            optimizer = TrajectoryOptimizer()
            t0 = time.perf_counter()
            optimizer.optimize(demo, OptimizationConfig(constraint=kind))
            scratch = time.perf_counter() - t0
            live = []
            for rho_min, rho_max in ((0.0055, 0.025), (0.005, 0.022), (0.006, 0.024), (0.005, 0.025)):
                t0 = time.perf_counter()
                optimizer.optimize(demo, OptimizationConfig(rho_min=rho_min, rho_max=rho_max, constraint=kind))
                live.append(time.perf_counter() - t0)
            print(
                f"  n={n:>6} {kind.value:>9}: from scratch {scratch * 1e3:7.0f} ms; "
                f"limits changed: median {statistics.median(live) * 1e3:6.1f} ms, max {max(live) * 1e3:6.1f} ms "
                f"(ratio to scratch {statistics.median(live) / scratch:.3f})"
            )


if __name__ == "__main__":
    main()
