"""The demonstration: the domain record every part of the studio passes around.

A demonstration is samples j = 0..n of time, end-effector pose and hand stiffness (or tolerance),
as taught (paper 000 Sec. II). The spline optimization, the robot, the recordings store and the
file formats all take and return this one record.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from app.errors import DemonstrationError
from app.tolerance_map import tolerance_from_stiffness

__all__ = ["DEMONSTRATION_RATE_HZ", "MAX_COORDINATE_M", "Demonstration", "ToleranceLimits"]

DEMONSTRATION_RATE_HZ = 100.0  # the rate a take is recorded at (paper 000: 100 Hz) [Hz]
MAX_COORDINATE_M = 100.0  # a robot cell is a few metres; larger coordinates are a unit mistake


class ToleranceLimits(Protocol):
    """What the stiffness-to-tolerance map needs of a configuration (eq. 3)."""

    rho_min: float
    rho_max: float
    mapping_shape: float
    uniform_stiffness: float


@dataclass(frozen=True)
class Demonstration:
    """A demonstration: samples j = 0..n of time, pose and stiffness (or tolerance).

    Attributes:
        t: Shape (n + 1,), strictly increasing [s].
        position: Shape (n + 1, 3) [m], end effector in the robot base frame.
        quaternion: Shape (n + 1, 4) unit (w, x, y, z), or None.
        stiffness: Shape (n + 1,), sigma in [0, 1], or None.
        tolerance: Shape (n + 1,), rho_j [m], or None (used when no stiffness is given).
        axis_tolerance: Shape (n + 1, 3), per-axis box tolerances rho_j,x, rho_j,y, rho_j,z [m]
            (eq. 11-12), or None; used by the box constraint in place of rho_j.
        weight: Shape (n + 1,), the weights w_j > 0 of eq. (5) (J1 = sum_j w_j ||s(u_j) - q_j||^2),
            or None for w_j = 1.
    """

    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray | None = None
    stiffness: np.ndarray | None = None
    tolerance: np.ndarray | None = None
    axis_tolerance: np.ndarray | None = None
    weight: np.ndarray | None = None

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
        far = np.abs(position) > MAX_COORDINATE_M
        if far.any():
            j = int(np.argmax(far.any(axis=1)))
            raise DemonstrationError(
                f"sample {j} is at {position[j].tolist()} m, farther than {MAX_COORDINATE_M:g} m from the robot's base "
                "on an axis; positions are in metres (a file in millimetres must be divided by 1000)"
            )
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
            q = q / np.maximum(np.abs(q).max(axis=1, keepdims=True), 1e-300)  # no overflow for huge entries
            norms = np.linalg.norm(q, axis=1)
            if np.any(norms < 1e-6):
                j = int(np.argmax(norms < 1e-6))
                raise DemonstrationError(f"the quaternion of sample {j} has zero length; it must be a unit quaternion")
            object.__setattr__(self, "quaternion", q / norms[:, None])
        if self.stiffness is not None:
            sigma = _sample_values("stiffness", self.stiffness, n, lambda v: (v >= 0) & (v <= 1), "in [0, 1]")
            object.__setattr__(self, "stiffness", sigma)
        if self.tolerance is not None:
            rho = _sample_values("tolerance", self.tolerance, n, lambda v: v > 0, "> 0 m")
            object.__setattr__(self, "tolerance", rho)
        if self.axis_tolerance is not None:
            rho = np.asarray(self.axis_tolerance, dtype=float)
            if rho.shape != (n, 3):
                raise DemonstrationError(f"per-axis tolerances must have shape ({n}, 3), got {rho.shape}")
            for k, axis in enumerate("xyz"):
                _sample_values(f"tolerance_{axis}", rho[:, k], n, lambda v: v > 0, "> 0 m")
            object.__setattr__(self, "axis_tolerance", rho)
        if self.weight is not None:
            w = _sample_values("weight", self.weight, n, lambda v: v > 0, "> 0 (w_j of eq. 5)")
            object.__setattr__(self, "weight", w)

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

    @property
    def weights(self) -> np.ndarray:
        """Shape (n + 1,), w_j of eq. (5): the weight column, else ones."""
        return np.ones(self.n_samples) if self.weight is None else self.weight

    def sigma(self, config: ToleranceLimits) -> np.ndarray:
        """The stiffness of every sample: the stiffness column; else inferred from the tolerance columns;
        else the configuration's uniform stiffness (a plain t, x, y, z demonstration).

        A tolerance rho_j is read back through eq. (3) with the configuration's limits:
        sigma_j = (rho_max - rho_j) / (rho_max - rho_min), clipped to [0, 1]; with per-axis
        tolerances only, rho_j is their smallest. With rho_min = rho_max every tolerance maps to the
        same tube and sigma_j is 0.
        """
        if self.stiffness is not None:
            return self.stiffness
        rho = self.tolerance
        if rho is None and self.axis_tolerance is not None:
            rho = self.axis_tolerance.min(axis=1)
        if rho is not None:
            span = config.rho_max - config.rho_min
            if span <= 0:  # rho_min = rho_max: every tolerance maps to the same tube
                return np.zeros_like(rho)
            return np.clip((config.rho_max - rho) / span, 0.0, 1.0)
        return np.full(self.n_samples, float(config.uniform_stiffness))

    @property
    def stiffness_source(self) -> str:
        """Where the stiffness comes from: "stiffness", "tolerance" (columns) or "uniform"."""
        if self.stiffness is not None:
            return "stiffness"
        return "tolerance" if self.tolerance is not None or self.axis_tolerance is not None else "uniform"

    def position_tolerance(self, config: ToleranceLimits) -> np.ndarray:
        """rho_j [m]: the given tolerance column, else mapped from stiffness (eq. 3)."""
        if self.stiffness is None and self.tolerance is not None:
            return self.tolerance
        if self.stiffness is None and self.tolerance is None and self.axis_tolerance is not None:
            return self.axis_tolerance.min(axis=1)
        return tolerance_from_stiffness(self.sigma(config), config.rho_min, config.rho_max, config.mapping_shape)

    def box_tolerance(self, config: ToleranceLimits) -> np.ndarray:
        """rho_j,k [m] for the box constraint: shape (n + 1, 3) from the per-axis columns, else (n + 1,)."""
        if self.axis_tolerance is not None:
            return self.axis_tolerance
        return self.position_tolerance(config)

    def with_stiffness(self, stiffness: np.ndarray) -> Demonstration:
        """The same demonstration with another stiffness profile (e.g. from an sEMG recording)."""
        return replace(self, stiffness=stiffness)


def _sample_values(name: str, values, n: int, valid, rule: str) -> np.ndarray:
    """Shape (n,): one finite value a sample, each ``valid``; else the first sample that is not is named.

    Args:
        valid: maps the values to a mask of the valid ones.
        rule: what valid means, for the message ("in [0, 1]", "> 0 m").
    """
    values = np.asarray(values, dtype=float).ravel()
    if values.shape != (n,):
        raise DemonstrationError(f"{name} must have {n} values, got {values.shape[0]}")
    _check_finite(name, values)
    invalid = ~valid(values)
    if invalid.any():
        j = int(np.argmax(invalid))
        raise DemonstrationError(f"{name} must be {rule}, got {values[j]:g} at sample {j}")
    return values


def _check_finite(name: str, values: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        j = int(np.argmax(bad.reshape(len(values), -1).any(axis=1)))
        raise DemonstrationError(f"{name} must be finite numbers, but sample {j} holds NaN or inf")
