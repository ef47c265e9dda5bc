"""Constrained smoothing B-splines with per-sample tolerances (paper 000 Sec. III, App. A-B)."""

from app.splines.bspline import BSpline, basis_functions, clamped_uniform_knots, roughness_matrix
from app.splines.constraints import (
    ConstraintType,
    constraint_type,
    cylinder_frames,
    tolerance_from_stiffness,
    violation_ratios,
)
from app.splines.pipeline import (
    Demonstration,
    OptimizationConfig,
    OptimizationResult,
    OrientationSpline,
    SplineResult,
    TrajectoryOptimizer,
    optimize_demonstration,
)
from app.splines.search import FitCache, SearchResult, minimum_control_points
from app.splines.smoothing import SplineFitProblem, smoothing_spline
from app.splines.solve import ConstrainedSolution, solve_constrained

__all__ = [
    "BSpline",
    "ConstrainedSolution",
    "ConstraintType",
    "Demonstration",
    "FitCache",
    "OptimizationConfig",
    "OptimizationResult",
    "OrientationSpline",
    "SearchResult",
    "SplineFitProblem",
    "SplineResult",
    "TrajectoryOptimizer",
    "basis_functions",
    "clamped_uniform_knots",
    "constraint_type",
    "cylinder_frames",
    "minimum_control_points",
    "optimize_demonstration",
    "roughness_matrix",
    "smoothing_spline",
    "solve_constrained",
    "tolerance_from_stiffness",
    "violation_ratios",
]
