"""The Franka Panda's motion limits and how close a sampled trajectory comes to them.

Source of every number: Franka Control Interface (FCI) documentation, "Robot and interface
specifications", table "Limits for Panda" (frankaemika.github.io/docs/control_parameters.html):
joint position q_min / q_max, velocity dq_max, acceleration ddq_max and jerk dddq_max per joint;
Cartesian translation 1.7 m/s, 13 m/s^2, 6500 m/s^3 and rotation 2.5 rad/s, 25 rad/s^2,
12500 rad/s^3 of the end effector. The same table is used by libfranka's rate limiter.

A limit ratio is the peak over the trajectory of |value| / limit; <= 1 means within the limit.
Derivatives are taken by finite differences of the samples (forward differences on the given
times), so the ratios are those a controller receiving the samples at their rate would see.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError

__all__ = ["LIMIT_KEYS", "PANDA_LIMITS", "LimitRatios", "PandaLimits", "limit_ratios", "sampled_ratios"]

LIMIT_KEYS = (
    "position",
    "velocity",
    "acceleration",
    "jerk",
    "cartesian_velocity",
    "cartesian_acceleration",
    "cartesian_jerk",
)


@dataclass(frozen=True)
class PandaLimits:
    """Motion limits of the Panda (FCI "Limits for Panda").

    Attributes:
        q_min, q_max: Shape (7,), joint position limits [rad].
        dq_max: Shape (7,), joint velocity limits [rad/s].
        ddq_max: Shape (7,), joint acceleration limits [rad/s^2].
        dddq_max: Shape (7,), joint jerk limits [rad/s^3].
        translation: tool speed, acceleration, jerk limits [m/s, m/s^2, m/s^3].
        rotation: tool angular speed, acceleration, jerk limits [rad/s, rad/s^2, rad/s^3].
    """

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    dddq_max: np.ndarray
    translation: tuple[float, float, float] = (1.7, 13.0, 6500.0)
    rotation: tuple[float, float, float] = (2.5, 25.0, 12500.0)

    def joint(self, order: int) -> np.ndarray:
        """Shape (7,): the joint limit of a derivative order, 1 velocity, 2 acceleration, 3 jerk."""
        return (self.dq_max, self.ddq_max, self.dddq_max)[order - 1]


PANDA_LIMITS = PandaLimits(
    q_min=np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]),
    q_max=np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]),
    dq_max=np.array([2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100]),
    ddq_max=np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]),
    dddq_max=np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]),
)


@dataclass(frozen=True)
class LimitRatios:
    """Peak |value| / limit of a trajectory, per quantity (<= 1 within the limit).

    Attributes:
        values: the seven ratios, keyed by LIMIT_KEYS. Joint ratios are NaN when the trajectory
            has no joints (out of reach).
        per_joint: Shape (4, 7): position, velocity, acceleration, jerk ratio of each joint (NaN
            without joints).
    """

    values: dict[str, float]
    per_joint: np.ndarray

    @property
    def within_limits(self) -> bool:
        """Every known ratio <= 1 (ratios without joints are ignored)."""
        return all(not (v > 1.0) for v in self.values.values())

    @property
    def exceeded(self) -> list[str]:
        """The keys whose ratio is above 1."""
        return [k for k, v in self.values.items() if v > 1.0]

    def limiting(self) -> dict | None:
        """The quantity nearest to (or furthest over) its limit: ``{"quantity", "joint", "ratio"}``.

        ``joint`` is 1-7 for the joint quantities (the joint whose ratio is largest), None for the
        Cartesian ones; None when no ratio is known.
        """
        known = {k: v for k, v in self.values.items() if not np.isnan(v)}
        if not known:
            return None
        quantity = max(known, key=known.get)
        joint = None
        row = LIMIT_KEYS.index(quantity)
        if row < self.per_joint.shape[0] and not np.all(np.isnan(self.per_joint[row])):
            joint = int(np.nanargmax(self.per_joint[row])) + 1
        return {"quantity": quantity, "joint": joint, "ratio": float(known[quantity])}

    def as_dict(self) -> dict[str, float | None]:
        """The report's ``limit_ratios`` object: a number per key, None where unknown (no joints)."""
        return {k: (None if np.isnan(v) else float(v)) for k, v in self.values.items()}


def _derivatives(t: np.ndarray, values: np.ndarray, orders: int) -> list[np.ndarray]:
    """Forward differences of orders 1..orders on non-uniform times; each row is one step shorter."""
    out, times, current = [], t, values
    for _ in range(orders):
        dt = np.diff(times)
        current = np.diff(current, axis=0) / dt.reshape(-1, *([1] * (current.ndim - 1)))
        times = 0.5 * (times[1:] + times[:-1])
        out.append(current)
    return out


def _angular_velocity(t: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame omega between consecutive rotations, log(R_k+1 R_k^T) / dt, at the midpoints."""
    from scipy.spatial.transform import Rotation

    relative = Rotation.from_matrix(rotations[1:]) * Rotation.from_matrix(rotations[:-1]).inv()
    return relative.as_rotvec() / np.diff(t)[:, None], 0.5 * (t[1:] + t[:-1])


def limit_ratios(
    t: np.ndarray,
    position: np.ndarray,
    q: np.ndarray | None = None,
    rotations: np.ndarray | None = None,
    limits: PandaLimits = PANDA_LIMITS,
) -> LimitRatios:
    """The peak |value| / limit of a sampled trajectory for every quantity of LIMIT_KEYS.

    Args:
        t: Shape (k,), strictly increasing sample times [s], k >= 4.
        position: Shape (k, 3), tool position [m].
        q: Shape (k, 7), joint positions [rad], or None (joint ratios are then NaN).
        rotations: Shape (k, 3, 3), tool orientation, or None (no rotational terms).
        limits: the limit table.

    Returns:
        The ratios. The position ratio is |q - mid| / half-range (1 at a joint limit); the
        Cartesian ratios are the larger of the translational and the rotational ratio.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 4 or np.any(np.diff(t) <= 0):
        raise InvalidParameterError("limit ratios need at least 4 samples at strictly increasing times")
    position = np.asarray(position, dtype=float)
    values: dict[str, float] = {}
    per_joint = np.full((4, 7), np.nan)
    if q is not None:
        q = np.asarray(q, dtype=float)
        middle, half = 0.5 * (limits.q_max + limits.q_min), 0.5 * (limits.q_max - limits.q_min)
        per_joint[0] = np.max(np.abs(q - middle), axis=0) / half
        for order, rates in enumerate(_derivatives(t, q, 3), start=1):
            per_joint[order] = np.max(np.abs(rates), axis=0) / limits.joint(order)
    for key, row in zip(LIMIT_KEYS[:4], per_joint, strict=True):
        values[key] = float(np.max(row))
    linear = _derivatives(t, position, 3)
    angular: list[np.ndarray] = []
    if rotations is not None:
        omega, mid = _angular_velocity(t, np.asarray(rotations, dtype=float))
        angular = [omega, *_derivatives(mid, omega, 2)]
    for order, key in enumerate(LIMIT_KEYS[4:]):
        ratio = float(np.max(np.linalg.norm(linear[order], axis=1))) / limits.translation[order]
        if angular:
            ratio = max(ratio, float(np.max(np.linalg.norm(angular[order], axis=1))) / limits.rotation[order])
        values[key] = ratio
    return LimitRatios(values, per_joint)


def sampled_ratios(
    t: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    q: np.ndarray | None = None,
    dq: np.ndarray | None = None,
    ddq: np.ndarray | None = None,
    rotations: np.ndarray | None = None,
    omega: np.ndarray | None = None,
    limits: PandaLimits = PANDA_LIMITS,
) -> LimitRatios:
    """The ratios of a timed path whose exact velocities and accelerations are known at its samples.

    Each ratio is the larger of the samples' finite-difference ratio (:func:`limit_ratios`, what a
    controller receiving the samples sees at this rate) and the exact one: velocity and acceleration
    as given, jerk as the difference of the exact accelerations (angular: omega as given, its first
    and second differences). Finite differences of the positions average a peak over two or three
    steps, so at another phase of the sampling they can see more than at this one; the exact
    derivatives bound what any phase sees.

    Args:
        t, position, q, rotations: as for limit_ratios.
        velocity, acceleration: Shape (k, 3), the tool's exact derivatives [m/s, m/s^2].
        dq, ddq: Shape (k, 7), the joints' exact derivatives, with q.
        omega: Shape (k, 3), the tool's exact angular velocity [rad/s], with rotations.
    """
    base = limit_ratios(t, position, q, rotations, limits)
    values, per_joint = dict(base.values), base.per_joint.copy()
    if q is not None:
        exact = (dq, ddq, _derivatives(t, ddq, 1)[0])
        for order, rates in enumerate(exact, start=1):
            per_joint[order] = np.fmax(per_joint[order], np.max(np.abs(rates), axis=0) / limits.joint(order))
        for key, row in zip(LIMIT_KEYS[:4], per_joint, strict=True):
            values[key] = float(np.max(row))
    linear = (velocity, acceleration, _derivatives(t, acceleration, 1)[0])
    angular = (omega, *_derivatives(t, omega, 2)) if omega is not None else ()
    for order, key in enumerate(LIMIT_KEYS[4:]):
        ratio = float(np.max(np.linalg.norm(linear[order], axis=1))) / limits.translation[order]
        if angular:
            ratio = max(ratio, float(np.max(np.linalg.norm(angular[order], axis=1))) / limits.rotation[order])
        values[key] = max(values[key], ratio)
    return LimitRatios(values, per_joint)
