"""Where a constant-speed trajectory is slower than the speed asked, and the limit that binds there.

The cruise runs from the first moment the tool reaches the speed asked (within SPEED_SHARE) to the
last; the ramps at the start and the end are outside it. Inside it, every interval where the tool's
linear speed is below SPEED_SHARE of the speed asked is a slowdown, and the limit named for it is the
one used most where the tool is slowest (within SLOWEST_MARGIN_S of it): the largest ratio of each
quantity to the bound the timing used (TOPP-RA's share of the Panda's limits), among the joints'
velocities and accelerations, the tool's Cartesian axes and its rotation speed. The speed ramp along
the path is how the tool slows down, not why; it is named only when no other quantity is used to half
its bound there.
"""

from __future__ import annotations

import numpy as np

from app.robot.limits import PANDA_LIMITS, PandaLimits
from app.robot.timing import LIMIT_SHARE, RAMP_ACCELERATION, TimeLaw

__all__ = ["MAX_SLOWDOWNS", "SPEED_SHARE", "slowdowns"]

SPEED_SHARE = 0.98  # the tool cruises when its speed is within 2 % of the speed asked
SLOWEST_MARGIN_S = 0.005  # [s] around the slowest moment where its cause is looked for
MAX_SLOWDOWNS = 20  # the report names at most this many (the first ones)
STEP_S = 1e-3  # the rate the speed is looked at (the Panda's control rate)
RAMP = "the tool's speed ramp"


def _ratios(path, u: np.ndarray, du: np.ndarray, ddu: np.ndarray, limits: PandaLimits) -> dict[str, np.ndarray]:
    """Each quantity's |value| / the bound the timing used, at the samples (k,)."""
    out: dict[str, np.ndarray] = {}
    d1, d2 = path.points(u, 1), path.points(u, 2)
    speed_u = np.linalg.norm(d1, axis=1)
    along = np.einsum("ij,ij->i", d1, d2) / np.maximum(speed_u, 1e-12)  # d|p'|/du
    out[RAMP] = np.abs(along * du**2 + speed_u * ddu) / RAMP_ACCELERATION
    root3 = np.sqrt(3.0)
    axis_velocity = np.abs(d1 * du[:, None]).max(axis=1)
    axis_acceleration = np.abs(d2 * du[:, None] ** 2 + d1 * ddu[:, None]).max(axis=1)
    out["a Cartesian axis velocity"] = axis_velocity / (LIMIT_SHARE * limits.translation[0] / root3)
    out["a Cartesian axis acceleration"] = axis_acceleration / (LIMIT_SHARE * limits.translation[1] / root3)
    if path.orientation is not None:
        rotation = np.linalg.norm(path.angular_rate(u), axis=1) * du
        out["the tool's rotation speed"] = rotation / (LIMIT_SHARE * limits.rotation[0])
    if path.q_spline is not None:
        q1, q2 = path.q_spline(u, 1), path.q_spline(u, 2)
        velocity = np.abs(q1 * du[:, None]) / (LIMIT_SHARE * limits.dq_max)
        acceleration = np.abs(q2 * du[:, None] ** 2 + q1 * ddu[:, None]) / (LIMIT_SHARE * limits.ddq_max)
        for k in range(7):
            out[f"joint {k + 1} velocity"] = velocity[:, k]
            out[f"joint {k + 1} acceleration"] = acceleration[:, k]
    return out


def slowdowns(path, law: TimeLaw, speed: float, limits: PandaLimits = PANDA_LIMITS) -> list[dict]:
    """The cruise's slowdowns of a constant-speed law, each with the limit that binds there.

    Args:
        path: the timed path (app.robot.placed_path.PlacedPath: points, angular_rate, q_spline).
        law: the constant-speed law (before an export rate's stretch of less than a period).
        speed: the speed asked [m/s].
        limits: the limits the law keeps.

    Returns:
        At most MAX_SLOWDOWNS of ``{"t_start", "t_end", "min_speed", "limit", "ratio"}``: times [s],
        the lowest speed there [m/s], the quantity used most and its ratio to its bound.
    """
    t = law.t_start + np.arange(0.0, law.duration + 0.5 * STEP_S, STEP_S)
    u, du, ddu = law.evaluate(t)
    tool_speed = np.linalg.norm(path.points(u, 1), axis=1) * du
    cruising = np.flatnonzero(tool_speed >= SPEED_SHARE * speed)
    if len(cruising) < 2:
        return []
    slow = np.zeros(len(t), dtype=bool)
    slow[cruising[0] : cruising[-1]] = tool_speed[cruising[0] : cruising[-1]] < SPEED_SHARE * speed
    edges = np.flatnonzero(np.diff(np.r_[0, slow.astype(np.int8), 0]))
    ratios = _ratios(path, u, du, ddu, limits)
    margin = int(round(SLOWEST_MARGIN_S / STEP_S))
    out = []
    for start, stop in zip(edges[::2][:MAX_SLOWDOWNS], edges[1::2][:MAX_SLOWDOWNS], strict=True):
        slowest = start + int(np.argmin(tool_speed[start:stop]))
        around = slice(max(slowest - margin, 0), min(slowest + margin + 1, len(t)))
        used = {name: float(np.max(values[around])) for name, values in ratios.items()}
        limit = max((name for name in used if name != RAMP), key=used.get)
        if used[limit] < 0.5:
            limit = RAMP
        out.append(
            {
                "t_start": float(t[start]),
                "t_end": float(t[stop - 1]),
                "min_speed": float(np.min(tool_speed[start:stop])),
                "limit": limit,
                "ratio": used[limit],
            }
        )
    return out
