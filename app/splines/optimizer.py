"""The whole optimization of a demonstration: tolerances, minimum-N search, constrained solve.

With ``control_points = "minimal"`` the minimal-N search (app.splines.minimal) follows Alg. 1,
and the constrained spline is the one at the smallest N whose constrained problem is feasible;
Alg. 1's result is kept alongside (``SplineResult.paper``) so that the report can compare the two.

This is the one entry point that the command line, the HTTP API and the GUI call. A
:class:`TrajectoryOptimizer` keeps the least-squares fits of the demonstrations it has seen, so
that re-running with other tolerance limits or another lambda (the live sliders) skips the costly
part of the search. It may be called from several threads: the cache is guarded by a lock, and a
fit cache is used by one optimization at a time.
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import numpy as np

from app.demonstration import Demonstration
from app.metrics import approximation_error
from app.splines.bspline import BSpline
from app.splines.config import OptimizationConfig
from app.splines.constraints import (
    ConstraintType,
    SampleConstraints,
    cylinder_frames,
    smooth_cylinder_frames,
)
from app.splines.minimal import minimal_control_points
from app.splines.orientation import mean_quaternion, rotation_vectors
from app.splines.result import OptimizationResult, OrientationSpline, SplineResult
from app.splines.search import FitCache, fit_key, paper_control_points
from app.splines.solve import solve_constrained
from app.tolerance_map import tolerance_from_stiffness

__all__ = ["TrajectoryOptimizer", "optimize_demonstration"]


class TrajectoryOptimizer:
    """Optimizes demonstrations, keeping their least-squares fits between runs.

    Args:
        max_cached: how many (demonstration, channel) fit caches to keep.
    """

    def __init__(self, max_cached: int = 8) -> None:
        self._caches: dict[str, FitCache] = {}
        self._max_cached = max_cached
        self._lock = threading.Lock()
        self._keys: dict[tuple[int, int, int], tuple[object, str]] = {}  # identity -> (samples kept alive, digest)

    def _key(self, demo: Demonstration, points: np.ndarray, channel: str) -> str:
        """The digest of a channel's samples, remembered per demonstration object: the live sliders
        re-run the same demonstration, and hashing 57,000 samples costs milliseconds."""
        identity = (id(demo), id(points), hash(channel))
        with self._lock:
            kept = self._keys.get(identity)
            if kept is not None and kept[0][0] is demo and kept[0][1] is points:
                return kept[1]
        key = fit_key(demo.u, points, demo.weights, 3)
        with self._lock:
            self._keys[identity] = ((demo, points), key)
            while len(self._keys) > 2 * self._max_cached:
                self._keys.pop(next(iter(self._keys)))
        return key

    def _cache(self, u: np.ndarray, points: np.ndarray, weights: np.ndarray, key: str | None = None) -> FitCache:
        key = key or fit_key(u, points, weights, 3)
        with self._lock:
            cache = self._caches.pop(key, None) or FitCache(u, points, weights)
            self._caches[key] = cache  # most recent last
            while len(self._caches) > self._max_cached:
                self._caches.pop(next(iter(self._caches)))
        return cache

    def optimize(self, demo: Demonstration, config: OptimizationConfig | None = None) -> OptimizationResult:
        """Run paper 000 Alg. 1 (or the minimal-N search) on the position and, if present, the orientation."""
        config = config or OptimizationConfig()
        deadline = time.perf_counter() + config.time_budget_s
        u, weights = demo.u, demo.weights
        if config.constraint is ConstraintType.BOX:
            rho = demo.box_tolerance(config)
        else:
            rho = demo.position_tolerance(config)
        key = self._key(demo, demo.position, "position")
        position = self._channel(u, demo.position, weights, rho, config.constraint, config, deadline, "m", key)
        orientation = None
        if demo.quaternion is not None:
            reference = mean_quaternion(demo.quaternion)
            vectors = rotation_vectors(demo.quaternion, reference)
            rho_rot = tolerance_from_stiffness(
                demo.sigma(config), config.rho_min_rot, config.rho_max_rot, config.mapping_shape
            )
            key = self._key(demo, demo.quaternion, "orientation")
            result = self._channel(
                u, vectors, weights, rho_rot, config.rotation_constraint, config, deadline, "rad", key
            )
            orientation = OrientationSpline(result, reference)
        return OptimizationResult(demo, config, position, orientation)

    def _channel(self, u, points, weights, rho, kind, config, deadline, unit, key=None) -> SplineResult:
        cache = self._cache(u, points, weights, key)
        with cache.lock:  # one optimization at a time fills and reads a demonstration's fits
            return self._solve_channel(cache, points, rho, kind, config, deadline, unit)

    def _solve_channel(self, cache, points, rho, kind, config, deadline, unit) -> SplineResult:
        scalar_rho = rho if rho.ndim == 1 else rho.min(axis=1)

        def describe(j: int) -> str:
            return f"t index {j}, tolerance {scalar_rho[j]:.4g} {unit}"

        frames = _frames(cache, scalar_rho, config, describe, deadline) if kind is ConstraintType.CYLINDER else None
        along = config.cylinder_along if kind is ConstraintType.CYLINDER else 1.0
        constraints = SampleConstraints(rho, kind, frames, along)
        search = paper_control_points(cache, constraints, describe, config.n_start, deadline)
        problem = cache.problem(search.n_control_points)
        start = time.perf_counter()
        solution = solve_constrained(
            problem,
            config.lam,
            constraints,
            warm_start=search.control_points,
            deadline=deadline,
            warm_ratios=search.ratios,
        )
        solve_seconds = time.perf_counter() - start
        paper = _spline_result(
            cache, problem, solution, search.control_points, constraints, config, search, solve_seconds
        )
        if config.control_points != "minimal":
            return paper
        minimal = minimal_control_points(
            cache, constraints, config.lam, search.n_control_points, config.n_start, deadline
        )
        if minimal.solution is None:  # every smaller N is infeasible: Alg. 1's N is the minimum
            return replace(paper, minimal_seconds=minimal.seconds, n_decided=minimal.n_decided, paper=paper)
        problem = cache.problem(minimal.n_control_points)
        approximating = cache.approximating(minimal.n_control_points)
        if approximating is None:
            approximating = minimal.solution.control_points
        result = _spline_result(
            cache, problem, minimal.solution, approximating, constraints, config, search, minimal.solution_seconds
        )
        return replace(result, minimal_seconds=minimal.seconds, n_decided=minimal.n_decided, paper=paper)


def _frames(cache: FitCache, rho: np.ndarray, config: OptimizationConfig, describe, deadline) -> np.ndarray:
    """The cylinder frames: of the raw steps (tangent = paper) or of the stage-1 spline (smooth).

    The smooth axis is the unit tangent of the least-squares spline that Alg. 1's first stage finds
    under ball constraints of the same rho (the cylinder's own stage 1 needs the frames; the ball
    of radius rho lies inside a cylinder of half-length and radius rho, so this N also bounds it).
    """
    if config.tangent == "paper":
        key = ("frames", "paper")
        if key not in cache.memo:
            cache.memo[key] = cylinder_frames(cache.points)
        return cache.memo[key]
    ball = SampleConstraints(rho, ConstraintType.BALL)
    stage_one = paper_control_points(cache, ball, describe, config.n_start, deadline)
    key = ("frames", "smooth", stage_one.n_control_points)
    if key not in cache.memo:
        for old in [k for k in cache.memo if k[:2] == ("frames", "smooth")]:
            del cache.memo[old]  # one smooth estimate at a time
        velocity = cache.problem(stage_one.n_control_points).velocity(stage_one.control_points)
        cache.memo[key] = smooth_cylinder_frames(velocity)
    return cache.memo[key]


def _spline_result(cache, problem, solution, approximating, constraints, config, search, solve_seconds) -> SplineResult:
    final = solution.control_points
    rho = constraints.tolerance
    roughness = max(0.0, problem.roughness(final))  # an integral of a square: roundoff must not make it negative
    if solution.ratios is not None:  # the solve measured every sample already
        ratios = solution.ratios
        approximation = max(0.0, problem.quadratic_cost(final, config.lam) - config.lam * roughness)
    else:
        fitted = problem.evaluate(final)
        ratios = constraints.ratios(fitted - cache.points)
        approximation = approximation_error(fitted, cache.points, cache.weights)
    return SplineResult(
        spline=BSpline(final),
        approximating=BSpline(approximating),
        smoothing=BSpline(problem.solve(config.lam) if config.lam > 0 else approximating),
        tolerance=rho if rho.ndim == 1 else rho.min(axis=1),
        ratios=ratios,
        constraint=constraints.kind,
        lam=config.lam,
        J1=approximation,
        J2=roughness,
        max_violation_ratio=solution.max_violation_ratio,
        optimal=solution.optimal,
        search_seconds=search.seconds,
        solve_seconds=solve_seconds,
        n_tried=search.n_tried,
        status=solution.status,
        n_control_points_paper=search.n_control_points,
        axis_tolerance=rho if rho.ndim == 2 else None,
        frames=constraints.frames,
        cylinder_along=constraints.along,
    )


def optimize_demonstration(
    demo: Demonstration, config: OptimizationConfig | None = None, optimizer: TrajectoryOptimizer | None = None
) -> OptimizationResult:
    """Optimize one demonstration (paper 000 Alg. 1); pass an optimizer to reuse its fits."""
    return (optimizer or TrajectoryOptimizer()).optimize(demo, config)
