"""Per-sample tolerances and the box, ball and cylinder constraints, paper 000 eq. (3), (11)-(15).

A constraint is measured as a *violation ratio* per sample: deviation / rho_j measured the
constraint's way, <= 1 when the sample is inside its tolerance. The same ratio serves the
minimum-N search, the constrained solve, the report and the GUI's deviation plot.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from app.errors import DemonstrationError, InvalidParameterError

__all__ = [
    "ConstraintType",
    "SampleConstraints",
    "constraint_type",
    "STILL_M",
    "cylinder_frames",
    "frames_from_tangents",
    "never_moves",
    "smooth_cylinder_frames",
    "violation_ratios",
]


class ConstraintType(StrEnum):
    """The three convex admissible sets of paper 000 Sec. III-B."""

    BOX = "box"  # eq. (11)-(12), per-axis |e_k| <= rho_k
    BALL = "ball"  # eq. (13), ||e|| <= rho
    CYLINDER = "cylinder"  # eq. (14)-(15), |e_t| <= F rho along the tangent, ||e_n|| <= rho across


@dataclass(frozen=True, eq=False)
class SampleConstraints:
    """The admissible set of every sample: what the search, the solve and the report measure.

    Attributes:
        tolerance: Shape (n + 1,) rho_j, or (n + 1, d) per-axis rho_j,k (box only) [m or rad].
        kind: box, ball or cylinder.
        frames: Shape (3, n + 1, 3), the cylinder's (tangent, normal, binormal); cylinder only.
        along: the cylinder's along-path half-length as a factor of rho_j (eq. 14).
    """

    tolerance: np.ndarray
    kind: ConstraintType
    frames: np.ndarray | None = None
    along: float = 1.0

    def __post_init__(self) -> None:
        if self.kind is ConstraintType.CYLINDER and self.frames is None:
            raise InvalidParameterError("cylinder constraints need the frames of cylinder_frames()")
        if self.tolerance.ndim == 2 and self.kind is not ConstraintType.BOX:
            raise InvalidParameterError(
                f"per-axis tolerances apply to the box constraint only, not to the {self.kind.value}"
            )
        if not np.isfinite(self.along) or self.along <= 0:
            raise InvalidParameterError(f"the cylinder's along factor must be > 0, got {self.along}")

    def ratios(self, deviations: np.ndarray, samples: np.ndarray | None = None) -> np.ndarray:
        """Violation ratios of deviations at every sample, or at the given sample indices only.

        Args:
            deviations: Shape (n + 1, d), or (k, d) with samples given.
            samples: Shape (k,), indices of the rows of deviations, or None for all.
        """
        if samples is None:
            if self.kind is ConstraintType.CYLINDER:
                return self._cylinder_ratios(deviations)
            return violation_ratios(deviations, self.tolerance, self.kind, self.frames, self.along)
        frames = None if self.frames is None else self.frames[:, samples]
        return violation_ratios(deviations, self.tolerance[samples], self.kind, frames, self.along)

    def __call__(self, deviations: np.ndarray) -> np.ndarray:
        return self.ratios(deviations)

    def _cylinder_ratios(self, deviations: np.ndarray) -> np.ndarray:
        """eq. (14)-(15) at every sample, on contiguous per-component arrays (the hot path)."""
        frames_t = self.__dict__.get("_frames_t")
        if frames_t is None:
            frames_t = np.ascontiguousarray(self.frames.transpose(0, 2, 1))  # (axis, component, sample)
            object.__setattr__(self, "_frames_t", frames_t)
        d = np.ascontiguousarray(deviations.T)
        along, normal, binormal = (f[0] * d[0] + f[1] * d[1] + f[2] * d[2] for f in frames_t)
        axial = np.abs(along) if self.along == 1.0 else np.abs(along) / self.along
        return np.maximum(axial, np.sqrt(normal * normal + binormal * binormal)) / self.tolerance


def constraint_type(name: str | ConstraintType) -> ConstraintType:
    """Parse a constraint name, with a message listing the valid ones."""
    if isinstance(name, ConstraintType):
        return name
    try:
        return ConstraintType(str(name).strip().lower())
    except ValueError:
        valid = ", ".join(c.value for c in ConstraintType)
        raise InvalidParameterError(f"unknown constraint {name!r}; valid constraints are: {valid}") from None


_NEVER_MOVES = (
    "the demonstration never moves, so it has no tangent for cylinder constraints; use the ball or box constraint"
)
STILL_M = 1e-9  # [m] samples that all lie within this of each other (per axis) never moved: no tangent


def never_moves(points: np.ndarray) -> bool:
    """Whether the samples all lie within :data:`STILL_M` of each other (a hand held still: no path tangent).

    A held-still take differs only by rounding (1e-20 m here); a tangent from such steps is noise.
    """
    points = np.asarray(points, float)
    return len(points) < 2 or float(np.ptp(points, axis=0).max()) <= STILL_M


def cylinder_frames(points: np.ndarray) -> np.ndarray:
    """The rotations R_j = [t_j n_j b_j]^T of the cylinder constraint from raw steps, eq. (14)-(15).

    The paper's axis: t_j = (q_{j+1} - q_j) / ||q_{j+1} - q_j||; the last sample takes the last
    step's tangent, and samples where the hand pauses (zero-length step) take the nearest non-zero
    step's tangent. Tremor dominates such one-sample steps; :func:`smooth_cylinder_frames` gives
    the axis of a smooth estimate instead.

    Args:
        points: Shape (n + 1, 3), in [m].

    Returns:
        Shape (3, n + 1, 3), axes first (contiguous per axis, for speed): frames[0] are the
        tangents t_j, frames[1] the normals n_j, frames[2] the binormals b_j, i.e. frames[:, j] is
        R_j and R_j @ e expresses e in (tangent, normal, binormal) coordinates.
    """
    if never_moves(points):
        raise DemonstrationError(_NEVER_MOVES)
    steps = np.diff(points, axis=0)
    tangents = _unit_nearest_moving(steps, max(float(np.max(np.abs(points))), 1.0) * 1e-12)
    return frames_from_tangents(np.vstack([tangents, tangents[-1:]]))


def smooth_cylinder_frames(velocities: np.ndarray) -> np.ndarray:
    """Cylinder frames whose axis is the unit tangent of a smooth estimate of the path.

    Args:
        velocities: Shape (n + 1, 3), ds/du of a smooth spline at every u_j (the stage-1
            least-squares spline). Where it (nearly) vanishes, at a pause, the nearest sample
            with a direction lends its own.

    Returns:
        Shape (3, n + 1, 3), as :func:`cylinder_frames`.
    """
    speed = np.linalg.norm(velocities, axis=1)
    floor = 1e-9 * max(float(np.max(speed)), 1e-300)
    return frames_from_tangents(_unit_nearest_moving(velocities, floor))


def _unit_nearest_moving(vectors: np.ndarray, floor: float) -> np.ndarray:
    lengths = np.linalg.norm(vectors, axis=1)
    moving = lengths > floor
    if not moving.any():
        raise DemonstrationError(_NEVER_MOVES)
    if moving.all():
        return vectors / lengths[:, None]
    idx = np.flatnonzero(moving)
    # Nearest moving row for every row (ties go to the earlier one).
    positions = np.arange(len(vectors))
    right = np.clip(np.searchsorted(idx, positions), 0, len(idx) - 1)
    left = np.clip(right - 1, 0, len(idx) - 1)
    nearest = np.where(np.abs(idx[left] - positions) <= np.abs(idx[right] - positions), idx[left], idx[right])
    return vectors[nearest] / lengths[nearest][:, None]


def frames_from_tangents(tangents: np.ndarray) -> np.ndarray:
    """R_j = [t_j n_j b_j]^T from unit tangents: n_j the normalized largest of t_j x i, t_j x j,
    t_j x k (the one across the axis on which t_j has its smallest component), b_j = t_j x n_j.

    Args:
        tangents: Shape (n + 1, 3), unit vectors.

    Returns:
        Shape (3, n + 1, 3), as :func:`cylinder_frames`.
    """
    t = np.asarray(tangents, dtype=float)
    tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]
    axis = np.argmin(np.abs(t), axis=1)  # ||t x e_k||^2 = 1 - t_k^2: largest where |t_k| is smallest
    zero = np.zeros_like(tx)
    normals = np.empty_like(t)
    # t x e_x = (0, tz, -ty), t x e_y = (-tz, 0, tx), t x e_z = (ty, -tx, 0)
    normals[:, 0] = np.where(axis == 0, zero, np.where(axis == 1, -tz, ty))
    normals[:, 1] = np.where(axis == 0, tz, np.where(axis == 1, zero, -tx))
    normals[:, 2] = np.where(axis == 0, -ty, np.where(axis == 1, tx, zero))
    normals /= np.sqrt(np.sum(normals * normals, axis=1))[:, None]
    nx, ny, nz = normals[:, 0], normals[:, 1], normals[:, 2]
    binormals = np.stack([ty * nz - tz * ny, tz * nx - tx * nz, tx * ny - ty * nx], axis=1)
    return np.stack([t, normals, binormals], axis=0)


def violation_ratios(
    deviations: np.ndarray,
    tolerance: np.ndarray,
    kind: ConstraintType,
    frames: np.ndarray | None = None,
    along: float = 1.0,
) -> np.ndarray:
    """Per-sample deviation / tolerance, measured the constraint's way (<= 1 inside).

    Args:
        deviations: Shape (n + 1, d), s(u_j) - q_j.
        tolerance: Shape (n + 1,) or, for the box, (n + 1, d): rho_j (per axis for the box).
        kind: the constraint type.
        frames: Shape (3, n + 1, 3), from cylinder_frames; needed for the cylinder.
        along: the cylinder's along-path half-length as a factor of rho_j (eq. 14's epsilon_j =
            along * rho_j; the across-path radius delta_j of eq. 15 is rho_j).

    Returns:
        Shape (n + 1,).
    """
    if kind is ConstraintType.BOX:
        scaled = np.abs(deviations) / tolerance if tolerance.ndim == 2 else np.abs(deviations)
        worst = scaled[:, 0]
        for axis in range(1, scaled.shape[1]):  # a column-wise maximum: faster than max(axis=1) on (n, 3)
            worst = np.maximum(worst, scaled[:, axis])
        return worst if tolerance.ndim == 2 else worst / tolerance
    if kind is ConstraintType.BALL:
        return np.sqrt(np.einsum("jc,jc->j", deviations, deviations)) / tolerance
    if frames is None:
        raise InvalidParameterError("cylinder constraints need the frames of cylinder_frames()")
    axial = np.abs(_rowdot(frames[0], deviations))
    normal, binormal = _rowdot(frames[1], deviations), _rowdot(frames[2], deviations)
    radial = np.sqrt(normal * normal + binormal * binormal)
    if along != 1.0:
        axial = axial / along
    return np.maximum(axial, radial) / tolerance


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("jc,jc->j", a, b)
