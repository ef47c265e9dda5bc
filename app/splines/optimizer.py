"""The whole optimization of a demonstration: tolerances, minimum-N search, constrained solve.

This is the one entry point that the command line, the HTTP API and the GUI call. A
:class:`TrajectoryOptimizer` keeps the least-squares fits of the demonstrations it has seen, so
that re-running with other tolerance limits or another lambda (the live sliders) skips the costly
part of the search. It may be called from several threads: the cache is guarded by a lock, and a
fit cache is used by one optimization at a time.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from app.demonstration import Demonstration
from app.metrics import approximation_error
from app.splines.bspline import BSpline
from app.splines.config import OptimizationConfig
from app.splines.constraints import ConstraintType, cylinder_frames, tolerance_from_stiffness, violation_ratios
from app.splines.orientation import mean_quaternion, rotation_vectors
from app.splines.result import OptimizationResult, OrientationSpline, SplineResult
from app.splines.search import FitCache, fit_key, minimum_control_points
from app.splines.solve import solve_constrained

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

    def _cache(self, u: np.ndarray, points: np.ndarray) -> FitCache:
        weights = np.ones(points.shape[0])
        key = fit_key(u, points, weights, 3)
        with self._lock:
            cache = self._caches.pop(key, None) or FitCache(u, points, weights)
            self._caches[key] = cache  # most recent last
            while len(self._caches) > self._max_cached:
                self._caches.pop(next(iter(self._caches)))
        return cache

    def optimize(self, demo: Demonstration, config: OptimizationConfig | None = None) -> OptimizationResult:
        """Run paper 000 Alg. 1 on the position and, if present, on the orientation."""
        config = config or OptimizationConfig()
        deadline = time.perf_counter() + config.time_budget_s
        u = demo.u
        rho = demo.position_tolerance(config)
        frames = cylinder_frames(demo.position) if config.constraint is ConstraintType.CYLINDER else None
        position = self._channel(u, demo.position, rho, config.constraint, frames, config, deadline, "m")
        orientation = None
        if demo.quaternion is not None:
            reference = mean_quaternion(demo.quaternion)
            vectors = rotation_vectors(demo.quaternion, reference)
            rho_rot = tolerance_from_stiffness(
                demo.sigma(config), config.rho_min_rot, config.rho_max_rot, config.mapping_shape
            )
            result = self._channel(u, vectors, rho_rot, config.rotation_constraint, None, config, deadline, "rad")
            orientation = OrientationSpline(result, reference)
        return OptimizationResult(demo, config, position, orientation)

    def _channel(self, u, points, rho, kind, frames, config, deadline, unit) -> SplineResult:
        cache = self._cache(u, points)
        with cache.lock:  # one optimization at a time fills and reads a demonstration's fits
            return self._solve_channel(cache, points, rho, kind, frames, config, deadline, unit)

    def _solve_channel(self, cache, points, rho, kind, frames, config, deadline, unit) -> SplineResult:

        def ratios(dev: np.ndarray) -> np.ndarray:
            return violation_ratios(dev, rho, kind, frames)

        def describe(j: int) -> str:
            return f"t index {j}, tolerance {rho[j]:.4g} {unit}"

        search = minimum_control_points(cache, ratios, describe, config.n_start, deadline)
        problem = cache.problem(search.n_control_points)
        start = time.perf_counter()
        solution = solve_constrained(problem, config.lam, rho, kind, frames, search.control_points, deadline)
        solve_seconds = time.perf_counter() - start
        smoothing = problem.solve(config.lam) if config.lam > 0 else search.control_points
        final = solution.control_points
        fitted = problem.evaluate(final)  # once, for both the ratios and J1
        return SplineResult(
            spline=BSpline(final),
            approximating=BSpline(search.control_points),
            smoothing=BSpline(smoothing),
            tolerance=rho,
            ratios=ratios(fitted - points),
            constraint=kind,
            lam=config.lam,
            J1=approximation_error(fitted, points, cache.weights),
            J2=problem.roughness(final),
            max_violation_ratio=solution.max_violation_ratio,
            optimal=solution.optimal,
            search_seconds=search.seconds,
            solve_seconds=solve_seconds,
            n_tried=search.n_tried,
            status=solution.status,
        )


def optimize_demonstration(
    demo: Demonstration, config: OptimizationConfig | None = None, optimizer: TrajectoryOptimizer | None = None
) -> OptimizationResult:
    """Optimize one demonstration (paper 000 Alg. 1); pass an optimizer to reuse its fits."""
    return (optimizer or TrajectoryOptimizer()).optimize(demo, config)
