"""Benchmark of the spline core: Alg. 1, the constrained solve, live re-runs, the minimal-N search.

    python bench/bench_splines.py [--sizes 1000 6000 57000] [--ipopt-max 6000] [--no-baseline]

Realistic demonstrations (app.synthetic.obstacle_course: ~1.5 m of path with sharp corners,
8-12 Hz tremor of 1-3 mm, involuntary jerks of 4-8 mm with one inside a rho_min zone) at
100 Hz for 1,000 and 6,000 samples and at 1 kHz for 57,000 (the paper's 57.45 s demonstration).

The machine is shared, so every figure of this code is printed next to the same figure of a
*baseline measured in the same process*: the spline package as it was before this round
(git commit BASELINE_COMMIT, extracted to a temporary folder and imported as ``baseline_app``).
Their ratio does not depend on how busy the cores are. The IPOPT comparison (every sample a
constraint, CasADi SX + IPOPT) is first solve against first solve and warm against warm, all
measured in this run. Figures are printed, never asserted.
"""

from __future__ import annotations

# ruff: noqa: B023 (the lambdas of the timing loops are called at once, inside their iteration)
import argparse
import importlib
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np
import scipy.sparse as sp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.splines import (  # noqa: E402
    ConstraintType,
    Demonstration,
    FitCache,
    OptimizationConfig,
    SampleConstraints,
    TrajectoryOptimizer,
    cylinder_frames,
    paper_control_points,
    solve_constrained,
    tolerance_from_stiffness,
)
from app.synthetic import obstacle_course  # noqa: E402

LAM = 1e-5
BASELINE_COMMIT = "9149974"  # the spline core before round 2 (issue 13)
LIMITS = ((0.0055, 0.025), (0.005, 0.022), (0.006, 0.024), (0.005, 0.025))  # slider moves


def demonstration(n: int) -> Demonstration:
    duration = 57.45 if n > 20_000 else n / 100.0
    d = obstacle_course(n_samples=n, duration=duration, seed=0)
    return Demonstration(d.t, d.position, stiffness=d.stiffness)


def cases(sizes):
    """(n, demonstration, rho, kind, frames, constraints, fit cache) of every size and constraint type."""
    for n in sizes:
        demo = demonstration(n)
        rho = tolerance_from_stiffness(demo.stiffness, 0.005, 0.025)
        for kind in ConstraintType:
            frames = cylinder_frames(demo.position) if kind is ConstraintType.CYLINDER else None
            yield (
                n,
                demo,
                rho,
                kind,
                frames,
                SampleConstraints(rho, kind, frames),
                FitCache(demo.u, demo.position, np.ones(n)),
            )


def load_baseline():
    """The baseline spline package, imported as baseline_app (None if git cannot provide it)."""
    folder = Path(tempfile.gettempdir()) / f"bench_splines_baseline_{BASELINE_COMMIT}"
    package = folder / "baseline_app"
    if not package.exists():
        folder.mkdir(parents=True, exist_ok=True)
        try:
            archive = subprocess.run(
                ["git", "-C", str(ROOT), "archive", BASELINE_COMMIT, "app"], check=True, capture_output=True
            ).stdout
        except (OSError, subprocess.CalledProcessError):
            return None
        subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
        (folder / "app").rename(package)
        for path in package.rglob("*.py"):
            text = path.read_text(encoding="utf-8")
            path.write_text(
                re.sub(r"\bapp\.", "baseline_app.", text).replace("from app import", "from baseline_app import")
            )
    sys.path.insert(0, str(folder))
    return importlib.import_module("baseline_app.splines")


def timed(fn, repeats: int = 1) -> tuple[float, list[float], object]:
    """(first, all times in s, last result)."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return times[0], times, result


def ipopt_problem(problem, rho, kind, frames):
    """Every sample a constraint, CasADi SX + IPOPT: (build seconds, solver, bounds)."""
    start = time.perf_counter()
    ni = problem.n_control_points - 2
    band, rhs = problem.interior_system(LAM)
    diagonals = [band[3 - k, k:] for k in range(4)]
    M = sp.diags(diagonals + diagonals[1:], [0, 1, 2, 3, -1, -2, -3], shape=(ni, ni)).tocsc()
    M.sort_indices()
    x = casadi.SX.sym("x", 3 * ni)
    X = casadi.reshape(x, ni, 3)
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
        g = casadi.vertcat(casadi.sum2(E * t), casadi.sum2(E * n_) ** 2 + casadi.sum2(E * b_) ** 2)
        lbg, ubg = np.r_[-r, -np.inf * np.ones(len(r))], np.r_[r, r**2]
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    solver = casadi.nlpsol("baseline", "ipopt", {"x": x, "f": objective, "g": g}, options)
    warm = casadi.nlpsol(
        "baseline_warm", "ipopt", {"x": x, "f": objective, "g": g},
        {**options, "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-9,
         "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9},
    )  # fmt: skip
    return time.perf_counter() - start, solver, warm, lbg, ubg


def ipopt_objective(problem, out) -> float:
    ni = problem.n_control_points - 2
    interior = np.asarray(out["x"]).reshape(3, ni).T
    return problem.cost(np.vstack([problem.points[:1], interior, problem.points[-1:]]), LAM)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 6000, 57000])
    parser.add_argument("--ipopt-max", type=int, default=6000, help="largest n for the IPOPT comparison")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--no-baseline", action="store_true", help="skip the in-process baseline")
    parser.add_argument("--minimal-sizes", type=int, nargs="*", default=[6000, 57000])
    args = parser.parse_args()
    base = None if args.no_baseline else load_baseline()
    print(f"cores: {os.cpu_count()}, load average at start: {os.getloadavg()[0]:.1f}")
    print(f"baseline: {'commit ' + BASELINE_COMMIT + ' in this process' if base else 'not run'}\n")

    print("1. Alg. 1 from scratch (fresh fit cache) and the second stage (median of repeated solves), lambda 1e-5,")
    print("   rho 5-25 mm, paper tangent; 'base' = the baseline in this process, 'x' = base / ours; the second stage")
    print("   is given Alg. 1's ratios with its warm start, as the optimizer does")
    header = f"{'n':>6} {'type':>9} {'N+1':>5} {'alg1 ms':>9} {'base':>8} {'x':>5} {'solve ms':>9} {'base':>8} {'x':>5}"
    print(header + f" {'max ratio':>12}")
    for n, demo, rho, kind, frames, constraints, cache in cases(args.sizes):
        alg1, _, search = timed(lambda c=cache, k=constraints: paper_control_points(c, k, str))
        problem = cache.problem(search.n_control_points)
        _, solves, solution = timed(
            lambda p=problem, k=constraints, s=search: solve_constrained(
                p, LAM, k, warm_start=s.control_points, warm_ratios=s.ratios
            ),
            args.repeats,
        )
        line = f"{n:>6} {kind.value:>9} {search.n_control_points:>5} {alg1 * 1e3:>9.1f}"
        base_alg1 = base_solve = None
        if base:
            bcache = base.FitCache(demo.u, demo.position, np.ones(n))
            bratio = lambda d, k=kind, f=frames: base.violation_ratios(d, rho, base.ConstraintType(k.value), f)  # noqa: E731
            base_alg1, _, bsearch = timed(lambda: base.minimum_control_points(bcache, bratio, str))
            bproblem = bcache.problem(bsearch.n_control_points)
            bkind = base.ConstraintType(kind.value)
            _, bsolves, _ = timed(
                lambda: base.solve_constrained(bproblem, LAM, rho, bkind, frames, bsearch.control_points),
                args.repeats,
            )
            base_solve = statistics.median(bsolves)
        solve = statistics.median(solves)
        line += f" {base_alg1 * 1e3:>8.1f} {base_alg1 / alg1:>5.1f}" if base_alg1 else f" {'-':>8} {'-':>5}"
        line += f" {solve * 1e3:>9.2f}"
        line += f" {base_solve * 1e3:>8.2f} {base_solve / solve:>5.1f}" if base_solve else f" {'-':>8} {'-':>5}"
        print(line + f" {solution.max_violation_ratio:>12.9f}", flush=True)

    print("\n2. The same second stage against IPOPT (every sample a constraint), like with like:")
    print("   first solve = the first call after building; warm = a second call started from the first's solution;")
    print("   ours is also given Alg. 1's ratios (as the optimizer does), which IPOPT has no use for")
    print(
        f"{'n':>6} {'type':>9} {'ours 1st ms':>11} {'ipopt 1st s':>11} {'x':>6} {'ours warm ms':>12} "
        f"{'ipopt warm s':>12} {'x':>6} {'ipopt build s':>13} {'obj rel diff':>12}"
    )
    for n, _demo, rho, kind, frames, constraints, cache in cases(s for s in args.sizes if s <= args.ipopt_max):
        search = paper_control_points(cache, constraints, str)
        problem = cache.problem(search.n_control_points)
        first, _, solution = timed(
            lambda: solve_constrained(
                problem, LAM, constraints, warm_start=search.control_points, warm_ratios=search.ratios
            )
        )
        _, solves, _ = timed(  # warm: started from the first solve's solution, as IPOPT's warm call is
            lambda: solve_constrained(
                problem, LAM, constraints, warm_start=solution.control_points, warm_ratios=solution.ratios
            ),
            args.repeats,
        )
        build, solver, warm_solver, lbg, ubg = ipopt_problem(problem, rho, kind, frames)
        x0 = search.control_points[1:-1].T.ravel()
        ipopt_first, _, out = timed(lambda: solver(x0=x0, lbg=lbg, ubg=ubg))
        _, warm_times, _ = timed(
            lambda: warm_solver(x0=out["x"], lam_x0=out["lam_x"], lam_g0=out["lam_g"], lbg=lbg, ubg=ubg), 3
        )
        ipopt_warm = statistics.median(warm_times)
        ours_warm = statistics.median(solves)
        diff = abs(ipopt_objective(problem, out) - solution.objective) / solution.objective
        print(
            f"{n:>6} {kind.value:>9} {first * 1e3:>11.2f} {ipopt_first:>11.3f} {ipopt_first / first:>5.0f}x "
            f"{ours_warm * 1e3:>12.2f} {ipopt_warm:>12.3f} {ipopt_warm / ours_warm:>5.0f}x "
            f"{build:>13.2f} {diff:>12.2e}",
            flush=True,
        )

    print("\n3. Whole pipeline (TrajectoryOptimizer.optimize: Alg. 1 + second stage + result), default settings")
    print(
        "   (smooth tangent for the cylinder): from scratch, and the live case of only the limits changed (median of 4)"
    )
    for n in [s for s in args.sizes if s >= 6000]:
        demo = demonstration(n)
        for kind in ConstraintType:
            optimizer = TrajectoryOptimizer()
            scratch, _, _ = timed(lambda o=optimizer, k=kind: o.optimize(demo, OptimizationConfig(constraint=k)))
            live = [
                timed(lambda o=optimizer, k=kind, a=a, b=b: o.optimize(
                    demo, OptimizationConfig(rho_min=a, rho_max=b, constraint=k)))[0]
                for a, b in LIMITS
            ]  # fmt: skip
            line = (
                f"  n={n:>6} {kind.value:>9}: from scratch {scratch * 1e3:7.0f} ms; limits changed: median "
                f"{statistics.median(live) * 1e3:6.1f} ms, max {max(live) * 1e3:6.1f} ms"
            )
            if base:
                boptimizer = base.TrajectoryOptimizer()
                bdemo = base.Demonstration(demo.t, demo.position, stiffness=demo.stiffness)
                bconfig = base.OptimizationConfig
                bscratch, _, _ = timed(lambda: boptimizer.optimize(bdemo, bconfig(constraint=kind.value)))
                blive = [
                    timed(lambda a=a, b=b: boptimizer.optimize(
                        bdemo, bconfig(rho_min=a, rho_max=b, constraint=kind.value)))[0]
                    for a, b in LIMITS
                ]  # fmt: skip
                line += (
                    f" | baseline (paper tangent): scratch {bscratch * 1e3:7.0f} ms, live median "
                    f"{statistics.median(blive) * 1e3:6.1f} ms; "
                    f"live x {statistics.median(blive) / statistics.median(live):.1f}"
                )
            print(line, flush=True)

    print("\n4. control_points = minimal: the smallest N whose constrained problem is feasible (every N below Alg. 1's")
    print("   decided); search = the minimal-N search after Alg. 1, pipeline = the whole optimization from scratch")
    for n in args.minimal_sizes:
        demo = demonstration(n)
        for kind in ConstraintType:
            config = OptimizationConfig(constraint=kind, control_points="minimal")
            pipeline, _, result = timed(lambda c=config: TrajectoryOptimizer().optimize(demo, c))
            pos = result.position
            print(
                f"  n={n:>6} {kind.value:>9}: N+1 {pos.spline.n_control_points:>4} "
                f"(Alg. 1: {pos.n_control_points_paper:>4}), "
                f"{pos.n_decided} N decided, search {pos.minimal_seconds:6.2f} s, pipeline {pipeline:6.2f} s; "
                f"J2 {pos.J2:.3g} (Alg. 1: {pos.paper.J2:.3g})",
                flush=True,
            )
    print(f"\nload average at the end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
