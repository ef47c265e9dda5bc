"""What an optimization returns: the splines, how they were found, and the report JSON (docs/formats.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.demonstration import Demonstration
from app.metrics import finite_difference_derivatives, jerk_mav_mhav, motion_peaks
from app.splines.bspline import BSpline
from app.splines.config import OptimizationConfig
from app.splines.constraints import ConstraintType
from app.splines.sampling import sample_trajectory
from app.splines.solve import FEASIBILITY_TOLERANCE, SOLVER_NAME

__all__ = ["OptimizationResult", "OrientationSpline", "SplineResult"]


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
        n_control_points_paper: N + 1 of Alg. 1 (the first N whose least-squares spline is feasible).
        axis_tolerance: Shape (n + 1, 3), per-axis box tolerances when used, else None (then
            ``tolerance`` is their smallest per sample, for display).
        frames: Shape (3, n + 1, 3), the cylinder frames used, else None.
        cylinder_along: the cylinder's along-path half-length factor.
        minimal_seconds: time of the minimal-N search (0 unless control_points = minimal).
        n_decided: values of N decided by the minimal-N search.
        paper: with control_points = minimal, the result at Alg. 1's N, for comparison.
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
    n_control_points_paper: int = 0
    axis_tolerance: np.ndarray | None = None
    frames: np.ndarray | None = None
    cylinder_along: float = 1.0
    minimal_seconds: float = 0.0
    n_decided: int = 0
    paper: SplineResult | None = None

    @property
    def feasible(self) -> bool:
        """Every sample within its tolerance to within 1e-6."""
        return self.max_violation_ratio <= 1.0 + FEASIBILITY_TOLERANCE

    def report(self) -> dict:
        """The spline part of the optimization report (docs/formats.md)."""
        out = {
            "degree": self.spline.degree,
            "knots": self.spline.knots.tolist(),
            "control_points": self.spline.control_points.tolist(),
            "n_control_points": self.spline.n_control_points,
            "n_control_points_paper": self.n_control_points_paper or self.spline.n_control_points,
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
        if self.constraint is ConstraintType.CYLINDER:
            out["cylinder_along"] = self.cylinder_along
        if self.paper is not None:
            out["minimal_search_seconds"] = self.minimal_seconds
            out["n_decided"] = self.n_decided
            out["paper"] = {
                "n_control_points": self.paper.spline.n_control_points,
                "J1": self.paper.J1,
                "J2": self.paper.J2,
                "max_violation_ratio": self.paper.max_violation_ratio,
                "feasible": self.paper.feasible,
                "optimal": self.paper.optimal,
            }
        return out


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
        optimized trajectory (closed form), at the demonstration's samples; with
        control_points = minimal also of the spline at Alg. 1's N (``paper``)."""
        demo = self.demonstration
        vel, acc, jerk = finite_difference_derivatives(demo.t, demo.position)
        raw = motion_peaks(vel, acc)
        raw["jerk_mav"], raw["jerk_mhav"] = jerk_mav_mhav(jerk)
        out = {"demonstration": raw, "optimized": self._spline_metrics(self.position.spline)}
        if self.position.paper is not None:
            out["paper"] = self._spline_metrics(self.position.paper.spline)
        return out

    def _spline_metrics(self, spline: BSpline) -> dict[str, float]:
        u, duration = self.demonstration.u, self.demonstration.duration
        vel, acc, jerk = (spline.evaluate(u, r) / duration**r for r in (1, 2, 3))
        metrics = motion_peaks(vel, acc)
        metrics["jerk_mav"], metrics["jerk_mhav"] = jerk_mav_mhav(jerk)
        return metrics

    @property
    def compute_seconds(self) -> float:
        """The optimization's own time [s]: every channel's searches and solves (the figure both faces show)."""
        channels = [self.position] + ([self.orientation.result] if self.orientation is not None else [])
        return sum(c.search_seconds + c.solve_seconds + c.minimal_seconds for c in channels)

    def report(self) -> dict:
        """The optimization report JSON of docs/formats.md."""
        out = self.position.report()
        out["n_samples"] = self.demonstration.n_samples
        out["duration_s"] = self.demonstration.duration
        out["rho_min"], out["rho_max"] = self.config.rho_min, self.config.rho_max
        out["control_points_mode"] = self.config.control_points
        out["tangent"] = self.config.tangent
        if self.orientation is not None:
            out["orientation"] = self.orientation.report()
            out["rho_min_rot"], out["rho_max_rot"] = self.config.rho_min_rot, self.config.rho_max_rot
            out["feasible"] = bool(out["feasible"] and self.orientation.result.feasible)
            out["search_seconds"] += self.orientation.result.search_seconds
            out["solve_seconds"] += self.orientation.result.solve_seconds
        out["search_seconds"] += self.position.minimal_seconds
        if self.orientation is not None:
            out["search_seconds"] += self.orientation.result.minimal_seconds
        out["metrics"] = self.motion_metrics()
        return out
