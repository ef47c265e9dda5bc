"""Constrained smoothing B-splines with per-sample tolerances (paper 000 Sec. III, App. A-B)."""

from app.demonstration import Demonstration
from app.splines.bspline import BSpline, basis_functions, clamped_uniform_knots, roughness_matrix
from app.splines.config import OptimizationConfig
from app.splines.constraints import (
    STILL_M,
    ConstraintType,
    SampleConstraints,
    constraint_type,
    cylinder_frames,
    frames_from_tangents,
    never_moves,
    smooth_cylinder_frames,
    violation_ratios,
)
from app.splines.minimal import MinimalResult, minimal_control_points
from app.splines.optimizer import TrajectoryOptimizer, optimize_demonstration
from app.splines.result import OptimizationResult, OrientationSpline, SplineResult
from app.splines.sampling import MAX_RATE_HZ, RATE, sample_times, sample_trajectory
from app.splines.search import FitCache, SearchResult, paper_control_points
from app.splines.smoothing import SplineFitProblem, smoothing_spline
from app.splines.solve import ConstrainedSolution, FeasibilityDecision, decide_feasibility, solve_constrained
from app.tolerance_map import tolerance_from_stiffness

__all__ = [
    "MAX_RATE_HZ",
    "RATE",
    "STILL_M",
    "BSpline",
    "ConstrainedSolution",
    "ConstraintType",
    "Demonstration",
    "FeasibilityDecision",
    "FitCache",
    "MinimalResult",
    "OptimizationConfig",
    "OptimizationResult",
    "OrientationSpline",
    "SampleConstraints",
    "SearchResult",
    "SplineFitProblem",
    "SplineResult",
    "TrajectoryOptimizer",
    "basis_functions",
    "clamped_uniform_knots",
    "constraint_type",
    "cylinder_frames",
    "never_moves",
    "decide_feasibility",
    "frames_from_tangents",
    "minimal_control_points",
    "paper_control_points",
    "optimize_demonstration",
    "roughness_matrix",
    "sample_times",
    "sample_trajectory",
    "smooth_cylinder_frames",
    "smoothing_spline",
    "solve_constrained",
    "tolerance_from_stiffness",
    "violation_ratios",
]
