"""Random reachable demonstrations for property tests: figure eights, spirals, corners and pauses,
with and without a taught orientation, in front of the Panda (none was tuned for the exporter)."""

import numpy as np
from scipy.spatial.transform import Rotation

from app.demonstration import Demonstration

SHAPES = ("figure-eight", "spiral", "corners", "pauses")
RATE_HZ = 100.0
# The tool pointing down, as at the Panda's ready pose (x forward, z down).
DOWN = Rotation.from_euler("x", np.pi)


def _shape(kind: str, s: np.ndarray, size: float, rng: np.random.Generator) -> np.ndarray:
    """Offsets (k, 3) [m] along the phase s in [0, 1]."""
    if kind == "figure-eight":
        return size * np.c_[np.sin(2 * np.pi * s), 0.5 * np.sin(4 * np.pi * s), 0.2 * np.sin(2 * np.pi * s)]
    if kind == "spiral":
        turns, angle = rng.uniform(1.5, 3.0), 2 * np.pi * rng.uniform(1.5, 3.0) * s
        del turns
        radius = size * (0.2 + 0.8 * s)
        return np.c_[radius * np.cos(angle), radius * np.sin(angle), 0.5 * size * s]
    corners = size * rng.uniform(-1.0, 1.0, size=(int(rng.integers(3, 7)), 3)) * np.array([1.0, 1.0, 0.4])
    if kind == "corners":  # straight segments with sharp corners
        knots = np.linspace(0.0, 1.0, len(corners))
        return np.column_stack([np.interp(s, knots, corners[:, k]) for k in range(3)])
    # pauses: a line whose progress stops at three places (the hand held still)
    hold = np.clip(np.cumsum(np.where(np.sin(6 * np.pi * s) > 0.6, 0.0, 1.0)), 0, None)
    progress = hold / hold[-1]
    return np.outer(progress - 0.5, corners[1] - corners[0])


def random_demonstration(seed: int, oriented: bool | None = None, kind: str | None = None) -> Demonstration:
    """A reachable demonstration: a shape of 4-15 cm in front of the robot, 3-8 s at 100 Hz."""
    rng = np.random.default_rng(seed)
    kind = kind or SHAPES[int(rng.integers(len(SHAPES)))]
    oriented = bool(rng.integers(2)) if oriented is None else oriented
    duration = rng.uniform(3.0, 8.0)
    t = np.arange(0.0, duration, 1.0 / RATE_HZ)
    s = t / t[-1]
    centre = np.array([rng.uniform(0.4, 0.55), rng.uniform(-0.15, 0.15), rng.uniform(0.3, 0.45)])
    position = centre + _shape(kind, s, rng.uniform(0.04, 0.15), rng)
    quaternion = None
    if oriented:  # a tilt of up to 0.4 rad that changes along the path, about a horizontal axis
        tilt = rng.uniform(0.1, 0.4) * np.sin(2 * np.pi * rng.uniform(0.5, 1.5) * s)
        axis = np.array([np.cos(rng.uniform(0, np.pi)), np.sin(rng.uniform(0, np.pi)), 0.0])
        rotations = Rotation.from_rotvec(tilt[:, None] * axis) * DOWN
        xyzw = rotations.as_quat()
        quaternion = np.c_[xyzw[:, 3], xyzw[:, :3]]
    stiffness = 0.5 + 0.4 * np.sin(2 * np.pi * rng.uniform(0.5, 2.0) * s)
    return Demonstration(t=t, position=position, quaternion=quaternion, stiffness=stiffness)
