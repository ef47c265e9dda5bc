"""The whole optimization of a demonstration: tolerances, minimum-N search, constrained solve.

This is the one entry point that the command line, the HTTP API and the GUI call. A
:class:`TrajectoryOptimizer` keeps the least-squares fits of the demonstrations it has seen, so
that re-running with other tolerance limits or another lambda (the live sliders) skips the costly
part of the search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields

import numpy as np

from app.errors import DemonstrationError, InvalidParameterError
from app.metrics import approximation_error, finite_difference_derivatives, jerk_mav_mhav, motion_peaks
from app.splines.bspline import BSpline
from app.splines.constraints import (
    ConstraintType,
    check_tolerance_limits,
    constraint_type,
    cylinder_frames,
    tolerance_from_stiffness,
    violation_ratios,
)
from app.splines.orientation import (
    angular_velocity,
    mean_quaternion,
    quaternions_from_rotation_vectors,
    rotation_vectors,
)
from app.splines.search import FitCache, fit_key, minimum_control_points
from app.splines.solve import FEASIBILITY_TOLERANCE, SOLVER_NAME, solve_constrained

__all__ = [
    "Demonstration",
    "OptimizationConfig",
    "OptimizationResult",
    "OrientationSpline",
    "SplineResult",
    "TrajectoryOptimizer",
    "optimize_demonstration",
    "sample_trajectory",
]


@dataclass(frozen=True)
class OptimizationConfig:
    """Parameters of one optimization; defaults follow paper 000's experiments.

    Attributes:
        rho_min: tolerance at full stiffness [m].
        rho_max: tolerance of a relaxed hand [m].
        rho_min_rot: orientation tolerance at full stiffness [rad] (0.1 degree).
        rho_max_rot: orientation tolerance of a relaxed hand [rad] (1 degree).
        lam: lambda, weight of the roughness J2 (paper: 1e-5).
        constraint: position constraint, box | ball | cylinder.
        rotation_constraint: orientation constraint, box (per axis, as in the paper) | ball.
        n_start: first N of the minimum-N search (N + 1 control points).
        mapping_shape: 0 for the paper's linear stiffness-to-tolerance map, else the shape of
            the nonlinear map (see tolerance_from_stiffness).
        time_budget_s: the whole optimization stops with a clear error after this long.
    """

    rho_min: float = 0.005
    rho_max: float = 0.025
    rho_min_rot: float = float(np.deg2rad(0.1))
    rho_max_rot: float = float(np.deg2rad(1.0))
    lam: float = 1e-5
    constraint: ConstraintType | str = ConstraintType.CYLINDER
    rotation_constraint: ConstraintType | str = ConstraintType.BOX
    n_start: int = 3
    mapping_shape: float = 0.0
    time_budget_s: float = 60.0

    @classmethod
    def from_mapping(cls, values) -> OptimizationConfig:
        """The configuration from any mapping (parsed options, a request body): unknown keys are ignored."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in dict(values).items() if k in names and v is not None})

    def __post_init__(self) -> None:
        check_tolerance_limits(self.rho_min, self.rho_max, "m")
        check_tolerance_limits(self.rho_min_rot, self.rho_max_rot, "rad")
        if not np.isfinite(self.lam) or self.lam < 0:
            raise InvalidParameterError(f"lambda must be a finite number >= 0, got {self.lam}")
        object.__setattr__(self, "constraint", constraint_type(self.constraint))
        rotation = constraint_type(self.rotation_constraint)
        if rotation is ConstraintType.CYLINDER:
            raise InvalidParameterError(
                "the cylinder constraint applies to positions only; use box or ball for orientation"
            )
        object.__setattr__(self, "rotation_constraint", rotation)
        if int(self.n_start) != self.n_start or self.n_start < 3:
            raise InvalidParameterError(f"n_start must be an integer >= 3 (4 control points), got {self.n_start}")
        if not np.isfinite(self.time_budget_s) or self.time_budget_s <= 0:
            raise InvalidParameterError(f"time_budget_s must be > 0, got {self.time_budget_s}")
        if not np.isfinite(self.mapping_shape):
            raise InvalidParameterError(f"mapping_shape must be finite, got {self.mapping_shape}")


@dataclass(frozen=True)
class Demonstration:
    """A demonstration: samples j = 0..n of time, pose and stiffness (or tolerance).

    Attributes:
        t: Shape (n + 1,), strictly increasing [s].
        position: Shape (n + 1, 3) [m], end effector in the robot base frame.
        quaternion: Shape (n + 1, 4) unit (w, x, y, z), or None.
        stiffness: Shape (n + 1,), sigma in [0, 1], or None.
        tolerance: Shape (n + 1,), rho_j [m], or None (used when no stiffness is given).
    """

    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray | None = None
    stiffness: np.ndarray | None = None
    tolerance: np.ndarray | None = None
    key: str = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        position = np.asarray(self.position, dtype=float)
        n = t.shape[0]
        if n < 4:
            raise DemonstrationError(f"a demonstration needs at least 4 samples for a cubic spline, got {n}")
        if position.shape != (n, 3):
            raise DemonstrationError(f"position must have shape ({n}, 3) to match t, got {position.shape}")
        _check_finite("t", t)
        _check_finite("position", position)
        steps = np.diff(t)
        if np.any(steps <= 0):
            j = int(np.argmax(steps <= 0)) + 1
            raise DemonstrationError(
                f"times must be strictly increasing, but t[{j}] = {t[j]:g} s follows t[{j - 1}] = {t[j - 1]:g} s"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", position)
        if self.quaternion is not None:
            q = np.asarray(self.quaternion, dtype=float)
            if q.shape != (n, 4):
                raise DemonstrationError(f"quaternion must have shape ({n}, 4), got {q.shape}")
            _check_finite("quaternion", q)
            norms = np.linalg.norm(q, axis=1)
            if np.any(norms < 1e-6):
                j = int(np.argmax(norms < 1e-6))
                raise DemonstrationError(f"the quaternion of sample {j} has zero length; it must be a unit quaternion")
            object.__setattr__(self, "quaternion", q / norms[:, None])
        if self.stiffness is not None:
            sigma = np.asarray(self.stiffness, dtype=float).ravel()
            if sigma.shape != (n,):
                raise DemonstrationError(f"stiffness must have {n} values, got {sigma.shape[0]}")
            _check_finite("stiffness", sigma)
            if sigma.min() < 0 or sigma.max() > 1:
                j = int(np.argmax((sigma < 0) | (sigma > 1)))
                raise DemonstrationError(f"stiffness must be in [0, 1], got {sigma[j]:g} at sample {j}")
            object.__setattr__(self, "stiffness", sigma)
        if self.tolerance is not None:
            rho = np.asarray(self.tolerance, dtype=float).ravel()
            if rho.shape != (n,):
                raise DemonstrationError(f"tolerance must have {n} values, got {rho.shape[0]}")
            _check_finite("tolerance", rho)
            if rho.min() <= 0:
                j = int(np.argmin(rho))
                raise DemonstrationError(f"tolerance must be > 0 m, got {rho[j]:g} at sample {j}")
            object.__setattr__(self, "tolerance", rho)
        object.__setattr__(self, "key", fit_key(t, position, np.ones(1), 3))

    @property
    def n_samples(self) -> int:
        """n + 1."""
        return self.t.shape[0]

    @property
    def duration(self) -> float:
        """t_n - t_0 [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def u(self) -> np.ndarray:
        """Shape (n + 1,), u_j = (t_j - t_0) / (t_n - t_0), eq. (20)."""
        return (self.t - self.t[0]) / self.duration

    def sigma(self, config: OptimizationConfig) -> np.ndarray:
        """The stiffness of every sample; inferred from the tolerance column when only it is given."""
        if self.stiffness is not None:
            return self.stiffness
        if self.tolerance is not None:
            return np.clip((config.rho_max - self.tolerance) / (config.rho_max - config.rho_min), 0.0, 1.0)
        raise DemonstrationError(
            "the demonstration has neither a stiffness nor a tolerance column; give one, or an sEMG recording"
        )

    def position_tolerance(self, config: OptimizationConfig) -> np.ndarray:
        """rho_j [m]: the given tolerance column, else mapped from stiffness."""
        if self.stiffness is None and self.tolerance is not None:
            return self.tolerance
        return tolerance_from_stiffness(self.sigma(config), config.rho_min, config.rho_max, config.mapping_shape)


def _check_finite(name: str, values: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        j = int(np.argmax(bad.reshape(len(values), -1).any(axis=1)))
        raise DemonstrationError(f"{name} must be finite numbers, but sample {j} holds NaN or inf")


@dataclass(frozen=True)
class SplineResult:
    """The optimized spline of one channel (position, or orientation rotation vectors).

    Attributes:
        spline: the constrained smoothing B-spline.
        approximating: the lambda = 0 spline at the same N (the search's answer and warm start).
        smoothing: the unconstrained smoothing spline at the same N and lambda.
        tolerance: Shape (n + 1,), rho_j.
        ratios: Shape (n + 1,), deviation / rho_j of the constrained spline at every sample.
        constraint: the constraint type.
        lam: lambda.
        J1: sum_j w_j ||s(u_j) - q_j||^2 (eq. 16).
        J2: integral over [0, 1] of ||s''(u)||^2.
        max_violation_ratio: max of ratios (<= 1 + 1e-6 when feasible).
        optimal: the solver converged to the optimum.
        search_seconds: time of the minimum-N search.
        solve_seconds: time of the constrained solve.
        n_tried: values of N checked by the search.
        status: how the constrained solve ended.
        solver: the numerical solver used.
    """

    spline: BSpline
    approximating: BSpline
    smoothing: BSpline
    tolerance: np.ndarray
    ratios: np.ndarray
    constraint: ConstraintType
    lam: float
    J1: float
    J2: float
    max_violation_ratio: float
    optimal: bool
    search_seconds: float
    solve_seconds: float
    n_tried: int
    status: str
    solver: str = SOLVER_NAME

    @property
    def feasible(self) -> bool:
        """Every sample within its tolerance to within 1e-6."""
        return self.max_violation_ratio <= 1.0 + FEASIBILITY_TOLERANCE

    def report(self) -> dict:
        """The spline part of the optimization report (shared/CONTRACT.md)."""
        return {
            "degree": self.spline.degree,
            "knots": self.spline.knots.tolist(),
            "control_points": self.spline.control_points.tolist(),
            "n_control_points": self.spline.n_control_points,
            "lambda": self.lam,
            "constraint": self.constraint.value,
            "J1": self.J1,
            "J2": self.J2,
            "max_violation_ratio": self.max_violation_ratio,
            "feasible": self.feasible,
            "optimal": self.optimal,
            "search_seconds": self.search_seconds,
            "solve_seconds": self.solve_seconds,
            "n_tried": self.n_tried,
            "status": self.status,
            "solver": self.solver,
        }


@dataclass(frozen=True)
class OrientationSpline:
    """The orientation channel: a spline of rotation vectors r(u) relative to a reference.

    R(u) = R_ref Exp(r(u)).
    """

    result: SplineResult
    reference: np.ndarray

    def report(self) -> dict:
        out = self.result.report()
        out["representation"] = "rotation vector r relative to the reference: R(u) = R_ref Exp(r(u))"
        out["reference_quaternion_wxyz"] = self.reference.tolist()
        return out


@dataclass(frozen=True)
class OptimizationResult:
    """A demonstration's optimized trajectory."""

    demonstration: Demonstration
    config: OptimizationConfig
    position: SplineResult
    orientation: OrientationSpline | None

    def sample(self, times: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The trajectory at the given times (default: the demonstration's), keeping its timing.

        Returns:
            Columns of the trajectory CSV: t, x, y, z, vx, vy, vz, ax, ay, az, and with orientation
            qw, qx, qy, qz, wx, wy, wz; each shape (k,).
        """
        demo = self.demonstration
        orientation = None
        if self.orientation is not None:
            orientation = (self.orientation.result.spline, self.orientation.reference)
        times = demo.t if times is None else np.asarray(times, dtype=float)
        return sample_trajectory(demo.t[0], demo.duration, self.position.spline, orientation, times)

    def motion_metrics(self) -> dict[str, dict[str, float]]:
        """Table II and Sec. VI-D figures of the demonstration (finite differences) and of the
        optimized trajectory (closed form), at the demonstration's samples."""
        demo = self.demonstration
        vel, acc, jerk = finite_difference_derivatives(demo.t, demo.position)
        raw = motion_peaks(vel, acc)
        raw["jerk_mav"], raw["jerk_mhav"] = jerk_mav_mhav(jerk)
        u, duration = demo.u, demo.duration
        spline = self.position.spline
        vel, acc, jerk = (spline.evaluate(u, r) / duration**r for r in (1, 2, 3))
        optimized = motion_peaks(vel, acc)
        optimized["jerk_mav"], optimized["jerk_mhav"] = jerk_mav_mhav(jerk)
        return {"demonstration": raw, "optimized": optimized}

    def report(self) -> dict:
        """The optimization report JSON of shared/CONTRACT.md."""
        out = self.position.report()
        out["n_samples"] = self.demonstration.n_samples
        out["duration_s"] = self.demonstration.duration
        out["rho_min"], out["rho_max"] = self.config.rho_min, self.config.rho_max
        if self.orientation is not None:
            out["orientation"] = self.orientation.report()
            out["rho_min_rot"], out["rho_max_rot"] = self.config.rho_min_rot, self.config.rho_max_rot
            out["feasible"] = bool(out["feasible"] and self.orientation.result.feasible)
            out["search_seconds"] += self.orientation.result.search_seconds
            out["solve_seconds"] += self.orientation.result.solve_seconds
        out["metrics"] = self.motion_metrics()
        return out


def sample_trajectory(
    t0: float,
    duration: float,
    position: BSpline,
    orientation: tuple[BSpline, np.ndarray] | None,
    times: np.ndarray,
) -> dict[str, np.ndarray]:
    """Trajectory CSV columns of splines over u = (t - t0) / duration (shared/CONTRACT.md).

    Args:
        t0, duration: the demonstration's start and length [s].
        position: the position spline.
        orientation: (rotation-vector spline, reference quaternion) or None.
        times: Shape (k,), when to sample [s].
    """
    u = np.clip((times - t0) / duration, 0.0, 1.0)
    pos, vel, acc = (position.evaluate(u, r) / duration**r for r in range(3))
    columns = {"t": np.asarray(times, dtype=float)}
    for name, values in (("", pos), ("v", vel), ("a", acc)):
        for axis, label in enumerate("xyz"):
            columns[name + label] = values[:, axis]
    if orientation is not None:
        spline, reference = orientation
        vectors = spline.evaluate(u)
        quat = quaternions_from_rotation_vectors(vectors, reference)
        omega = angular_velocity(vectors, spline.evaluate(u, 1) / duration, reference)
        for axis, label in enumerate(("qw", "qx", "qy", "qz")):
            columns[label] = quat[:, axis]
        for axis, label in enumerate(("wx", "wy", "wz")):
            columns[label] = omega[:, axis]
    return columns


class TrajectoryOptimizer:
    """Optimizes demonstrations, keeping their least-squares fits between runs.

    Args:
        max_cached: how many (demonstration, channel) fit caches to keep.
    """

    def __init__(self, max_cached: int = 8) -> None:
        self._caches: dict[str, FitCache] = {}
        self._max_cached = max_cached

    def _cache(self, u: np.ndarray, points: np.ndarray) -> FitCache:
        weights = np.ones(points.shape[0])
        key = fit_key(u, points, weights, 3)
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
