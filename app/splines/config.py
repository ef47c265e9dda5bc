"""The parameters of one optimization (paper 000 Sec. V-VI), declared once for every face."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError
from app.parameters import check_bounds, from_mapping, parameter
from app.splines.constraints import ConstraintType, constraint_type
from app.tolerance_map import check_tolerance_limits

__all__ = ["HTTP_TIME_BUDGET_S", "SCENE_TIME_BUDGET_S", "TIME_BUDGET_S", "OptimizationConfig"]

TIME_BUDGET_S = 60.0  # an optimization's default time budget (the command line's), the most an HTTP caller may ask [s]
HTTP_TIME_BUDGET_S = 30.0  # an HTTP caller's default budget, and the longest an export waits for a free slot [s]
SCENE_TIME_BUDGET_S = 20.0  # the budget of the 3D scene's own optimizations (each slider move) [s]

_CONSTRAINTS = tuple(c.value for c in ConstraintType)
_ROTATION_CONSTRAINTS = ("box", "ball")
CONTROL_POINTS = ("paper", "minimal")
TANGENTS = ("smooth", "paper")
SEMG_ALIGNMENTS = ("centred", "causal")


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
        uniform_stiffness: sigma of every sample when the demonstration has no stiffness, tolerance
            or sEMG (a plain t, x, y, z file); the GUI sends its stiffness slider's value.
        time_budget_s: the whole optimization stops with a clear error after this long.
        control_points: ``paper``: Alg. 1's N, the first whose least-squares spline is feasible;
            ``minimal``: the smallest N whose constrained problem is feasible (decided exactly for
            every N below Alg. 1's).
        tangent: the cylinder's axis at sample j: ``smooth``, the unit tangent of the stage-1
            least-squares spline at u_j; ``paper``, the raw step q_{j+1} - q_j of eq. (14).
        cylinder_along: the cylinder's along-path half-length as a factor of rho_j (eq. 14's
            epsilon_j = cylinder_along * rho_j; the across-path radius delta_j of eq. 15 is rho_j).
        semg_alignment: how stiffness from a recorded sEMG file is aligned with the motion:
            ``centred`` (the RMS window centred on each sample, no lag) or ``causal`` (the window
            ends at the sample, as live, lagging by half of it).
    """

    rho_min: float = parameter(
        0.005, "tolerance at full stiffness", unit="m", low=1e-5, high=1.0,
        display_scale=1000.0, display_unit="mm", slider=(0.5, 20.0, 0.1),
    )  # fmt: skip
    rho_max: float = parameter(
        0.025, "tolerance of a relaxed hand", unit="m", low=1e-5, high=1.0,
        display_scale=1000.0, display_unit="mm", slider=(1.0, 60.0, 0.5),
    )  # fmt: skip
    rho_min_rot: float = parameter(
        float(np.deg2rad(0.1)), "orientation tolerance at full stiffness", unit="rad", low=1e-6, high=float(np.pi),
        display_scale=float(np.rad2deg(1.0)), display_unit="deg", slider=(0.05, 5.0, 0.05),
    )  # fmt: skip
    rho_max_rot: float = parameter(
        float(np.deg2rad(1.0)), "orientation tolerance of a relaxed hand", unit="rad", low=1e-6, high=float(np.pi),
        display_scale=float(np.rad2deg(1.0)), display_unit="deg", slider=(0.1, 10.0, 0.1),
    )  # fmt: skip
    lam: float = parameter(
        1e-5, "smoothing weight lambda of the roughness J2", low=0.0, high=1e3, key="lambda",
    )  # fmt: skip
    constraint: ConstraintType | str = parameter(ConstraintType.CYLINDER, "position constraint", choices=_CONSTRAINTS)
    rotation_constraint: ConstraintType | str = parameter(
        ConstraintType.BOX, "orientation constraint (per axis as in the paper, or ball)", choices=_ROTATION_CONSTRAINTS
    )
    n_start: int = parameter(3, "first N of the minimum-N search (N + 1 control points)", low=3, high=100_000)
    mapping_shape: float = parameter(
        0.0, "0: the paper's linear stiffness-to-tolerance map; else the shape of the nonlinear map", low=-50, high=50
    )
    uniform_stiffness: float = parameter(
        0.0, "stiffness of every sample of a demonstration without stiffness, tolerance or sEMG", low=0.0, high=1.0
    )
    time_budget_s: float = parameter(
        TIME_BUDGET_S,
        "give up after this many seconds",
        unit="s",
        low=0.0,
        low_open=True,
        high=3600.0,
        flag="--time-budget",
    )
    control_points: str = parameter(
        "paper",
        "paper: Alg. 1's N (first feasible least-squares fit); minimal: the smallest N whose constrained problem "
        "is feasible",
        choices=CONTROL_POINTS,
    )
    tangent: str = parameter(
        "smooth",
        "cylinder axis: smooth (tangent of the stage-1 least-squares spline) or paper (raw sample difference)",
        choices=TANGENTS,
    )
    cylinder_along: float = parameter(
        1.0, "the cylinder's along-path half-length as a factor of rho", low=0.0, low_open=True, high=100.0,
    )  # fmt: skip
    semg_alignment: str = parameter(
        "centred",
        "stiffness from an sEMG file: centred RMS window (no lag) or causal (as live, half a window late)",
        choices=SEMG_ALIGNMENTS,
    )

    @classmethod
    def from_mapping(cls, values) -> OptimizationConfig:
        """The configuration from any mapping (parsed options, a request body): unknown keys are ignored."""
        return from_mapping(cls, values)

    def __post_init__(self) -> None:
        object.__setattr__(self, "constraint", constraint_type(self.constraint))
        try:
            rotation = constraint_type(self.rotation_constraint)
        except InvalidParameterError:
            raise InvalidParameterError(
                f"unknown rotation_constraint {str(self.rotation_constraint)[:40]!r}; valid rotation constraints are: "
                f"{', '.join(_ROTATION_CONSTRAINTS)}"
            ) from None
        if rotation is ConstraintType.CYLINDER:
            raise InvalidParameterError(
                "the cylinder constraint applies to positions only; use box or ball for orientation"
            )
        object.__setattr__(self, "rotation_constraint", rotation)
        check_bounds(self)
        check_tolerance_limits(self.rho_min, self.rho_max, "m")
        check_tolerance_limits(self.rho_min_rot, self.rho_max_rot, "rad", ("rho_min_rot", "rho_max_rot"))
