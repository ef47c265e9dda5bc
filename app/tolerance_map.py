"""The hand's stiffness to the tube's tolerance (paper 000 eq. 3), and the check of its limits.

Below the splines and the demonstration both: a demonstration maps its stiffness column to tolerances
with it, and app.splines builds every sample's constraint from them.
"""

from __future__ import annotations

import numpy as np

from app.errors import DemonstrationError, InvalidParameterError

__all__ = ["check_tolerance_limits", "tolerance_from_stiffness"]


def tolerance_from_stiffness(stiffness: np.ndarray, rho_min: float, rho_max: float, shape: float = 0.0) -> np.ndarray:
    """Tolerance rho from hand stiffness sigma: a stiffer hand gives a tighter tube.

    rho = rho_max - (rho_max - rho_min) * m(sigma), with m(sigma) = sigma (paper 000 eq. (3), whose
    printed direction is reversed: it widens the tube as stiffness rises, while Sec. I and V-A ask
    a stiffer hand for higher accuracy). With shape != 0 the monotone nonlinear map
    m(sigma) = (exp(shape * sigma) - 1) / (exp(shape) - 1) is used instead (the paper's future
    work, Sec. VI-E): shape > 0 keeps the tube wide until the hand is clearly stiff, shape < 0
    tightens it early.

    Args:
        stiffness: Shape (n,), sigma in [0, 1] (clipped).
        rho_min: the tolerance at full stiffness [m or rad], > 0.
        rho_max: the tolerance of a relaxed hand, >= rho_min.
        shape: the single shape parameter of the nonlinear map; 0 is linear.

    Returns:
        Shape (n,), rho_j.
    """
    check_tolerance_limits(rho_min, rho_max)
    if not np.isfinite(shape):
        raise InvalidParameterError(f"the mapping shape must be finite, got {shape}")
    sigma = np.clip(np.asarray(stiffness, dtype=float), 0.0, 1.0)
    if np.isnan(sigma).any():
        raise DemonstrationError("stiffness contains NaN; every sample needs a value in [0, 1]")
    if abs(shape) > 1e-9:
        sigma = np.expm1(shape * sigma) / np.expm1(shape)
    return rho_max - (rho_max - rho_min) * sigma


def check_tolerance_limits(
    rho_min: float, rho_max: float, unit: str = "m", names: tuple[str, str] = ("rho_min", "rho_max")
) -> None:
    """Raise a clear error unless 0 < rho_min <= rho_max, both finite; ``names`` are the fields' own."""
    low_name, high_name = names
    for name, value in ((low_name, rho_min), (high_name, rho_max)):
        if not np.isfinite(value) or value <= 0:
            raise InvalidParameterError(f"{name} must be a finite number > 0 {unit}, got {value}")
    if rho_min > rho_max:
        raise InvalidParameterError(
            f"{low_name} ({rho_min:g} {unit}) must not be larger than {high_name} ({rho_max:g} {unit})"
        )
