"""Synthetic demonstrations that behave like a human teaching the paper's tasks.

A hand moves between waypoints with minimum-jerk strokes, trembles (physiological tremor at
8-12 Hz, 1-3 mm) and now and then makes a short involuntary jerk (4-8 mm). The stiffness follows
the task's accuracy zones (red: high, yellow: intermediate, elsewhere: low), as in paper 000
Fig. 9. These are stand-ins for recorded demonstrations; they are labelled synthetic wherever
they are stored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SyntheticDemonstration", "corner_course", "obstacle_course", "tilted_welding"]

# The tilted welding task of Fig. 14: start, left and right welding points [m] (tilted +-0.5 rad).
TILTED_WELDING_POINTS = {"home": (0.5, 0.0, 0.40), "left": (0.5, 0.18, 0.22), "right": (0.5, -0.18, 0.22)}

# Stiffness asked for in paper 000's accuracy zones.
ZONE_STIFFNESS = {"red": 1.0, "yellow": 0.5, "free": 0.0}

# The compact course of sharp corners that the obstacle-course sample used before the winding path
# (about 1.6 m): a small, quick fixture for tests and benchmarks (corner_course).
CORNER_COURSE = [
    ((0.40, -0.30, 0.30), "free"),
    ((0.55, -0.30, 0.30), "yellow"),
    ((0.55, -0.15, 0.30), "yellow"),
    ((0.40, -0.15, 0.30), "red"),
    ((0.40, 0.00, 0.30), "red"),
    ((0.55, 0.00, 0.30), "free"),
    ((0.60, 0.12, 0.22), "red"),  # welding point 1
    ((0.50, 0.15, 0.35), "free"),
    ((0.45, 0.25, 0.22), "red"),  # welding point 2
    ((0.55, 0.30, 0.35), "free"),
    ((0.65, 0.25, 0.22), "red"),  # welding point 3
]

# A human's stroke between two waypoints takes longer the longer it is (a Fitts-like law) [s, s/m]:
# about 0.9 s for the 4 cm weave between two gates, 1.4 s for a 20 cm reach.
STROKE_BASE_S = 0.8
STROKE_PER_M = 3.0


def _obstacle_course_waypoints() -> tuple[list[tuple[tuple[float, float, float], str]], dict[int, float]]:
    """The obstacle course of Fig. 9 and where the hand pauses: a winding path, then three welding points.

    The winding path runs through five lanes of narrow gates (a gate every 3 cm along y, the hand
    weaving +-22 mm across each lane), joined by tight turns; the first and last lanes ask for
    intermediate accuracy, the three middle ones and every turn for the highest. Then the hand
    lifts over the obstacles onto three welding points (highest accuracy), pausing on each.
    Positions [m] in the base frame; pauses [s] of the unhurried course, at waypoint indices.
    """
    lanes = (0.39, 0.445, 0.50, 0.555, 0.61)  # x of each lane's centre line [m]
    lane_zones = ("yellow", "red", "red", "red", "yellow")
    gates = np.arange(-0.32, 0.08 + 1e-9, 0.03)  # y of the gates [m]
    weave, z = 0.022, 0.30
    course = [((lanes[0], float(gates[0]), z), "free")]
    for lane, (x, zone) in enumerate(zip(lanes, lane_zones, strict=True)):
        ys = gates if lane % 2 == 0 else gates[::-1]
        course += [((x + (weave if k % 2 == 0 else -weave), float(y), z), zone) for k, y in enumerate(ys[1:-1])]
        course.append(((x, float(ys[-1]), z), "red"))  # out of the lane
        if lane + 1 < len(lanes):
            course.append(((lanes[lane + 1], float(ys[-1]), z), "red"))  # the tight turn into the next lane
    pauses = {len(course) - 1: 1.0}  # at the end of the winding path
    welding = [
        ((0.52, 0.13, 0.37), "free"),
        ((0.60, 0.16, 0.22), "red"),  # welding point 1
        ((0.52, 0.20, 0.38), "free"),
        ((0.45, 0.23, 0.22), "red"),  # welding point 2
        ((0.53, 0.27, 0.38), "free"),
        ((0.62, 0.30, 0.22), "red"),  # welding point 3
    ]
    for point, zone in welding:
        course.append((point, zone))
        if zone == "red" and point != welding[-1][0]:
            pauses[len(course) - 1] = 1.0  # the weld
    rounded = [(tuple(round(float(c), 6) for c in point), zone) for point, zone in course]
    return rounded, pauses


# The obstacle course of Fig. 9 as (waypoint [m], accuracy zone of the stroke that ends there), and the
# pauses of the hand at some waypoints (index: seconds of the unhurried course).
OBSTACLE_COURSE, OBSTACLE_COURSE_PAUSES = _obstacle_course_waypoints()


@dataclass(frozen=True)
class SyntheticDemonstration:
    """A synthetic demonstration and the ground truth that generated it.

    Attributes:
        t: Shape (n,), time [s].
        position: Shape (n, 3), hand position [m] with tremor and jerks.
        stiffness: Shape (n,), sigma in [0, 1].
        ideal: Shape (n, 3), the intended path without tremor or jerks [m].
        quaternion: Shape (n, 4) (w, x, y, z) or None.
        jerk_times: Shape (k,), times of the planted involuntary jerks [s].
    """

    t: np.ndarray
    position: np.ndarray
    stiffness: np.ndarray
    ideal: np.ndarray
    quaternion: np.ndarray | None
    jerk_times: np.ndarray


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return s**3 * (10 - 15 * s + 6 * s**2)


def _stroke_durations(waypoints: np.ndarray) -> np.ndarray:
    """A human's own pace: each stroke takes STROKE_BASE_S + STROKE_PER_M * its length [s]."""
    return STROKE_BASE_S + STROKE_PER_M * np.linalg.norm(np.diff(waypoints, axis=0), axis=1)


def _strokes(
    waypoints: np.ndarray,
    t: np.ndarray,
    durations: np.ndarray,
    rest: float | None,
    pauses: dict[int, float] | None = None,
    overlap: float = 0.3,
) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping minimum-jerk submovements through the waypoints, as a human hand blends them.

    Each stroke i moves by waypoints[i + 1] - waypoints[i] with a minimum-jerk profile of relative
    duration ``durations[i]``; the next one starts before it ends (``overlap`` of its duration),
    which rounds the corners at speed (Flash and Hogan's superposition of submovements), unless the
    hand pauses at that waypoint (``pauses``: waypoint index -> relative seconds). The hand rests
    ``rest`` seconds at both ends (None: 5 % of the unscaled strokes' time); strokes and pauses are
    scaled together to fill the rest of ``t``.

    Returns:
        path: Shape (n, 3) [m].
        stroke: Shape (n,), the index of the stroke that dominates each sample.
    """
    pauses = pauses or {}
    durations = np.asarray(durations, dtype=float)
    pause = np.array([pauses.get(i + 1, 0.0) for i in range(len(durations) - 1)])
    steps = np.where(pause > 0, durations[:-1] + pause, durations[:-1] * (1 - overlap))
    starts = np.concatenate([[0.0], np.cumsum(steps)])
    total = starts[-1] + durations[-1]
    rest = 0.05 * total if rest is None else rest
    scale = (t[-1] - t[0] - 2 * rest) / total
    starts, durations = t[0] + rest + starts * scale, durations * scale
    path = np.repeat(waypoints[:1], len(t), axis=0)
    for i, (start, duration) in enumerate(zip(starts, durations, strict=True)):
        progress = _min_jerk(np.clip((t - start) / duration, 0.0, 1.0))
        path = path + progress[:, None] * (waypoints[i + 1] - waypoints[i])
    stroke = np.clip(np.searchsorted(starts + 0.5 * durations, t) - 1, 0, len(durations) - 1)
    return path, stroke


def _tremor(t: np.ndarray, stiffness: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Physiological tremor: 8-12 Hz, 1-3 mm, a little smaller when the hand is stiff."""
    noise = np.zeros((len(t), 3))
    for axis in range(3):
        freq = rng.uniform(8, 12)
        amp = rng.uniform(1e-3, 3e-3) / np.sqrt(3)
        drift = np.cumsum(rng.normal(0, 0.02, len(t)))  # slowly wandering phase
        noise[:, axis] = amp * np.sin(2 * np.pi * freq * t + drift) * (1.2 - 0.6 * stiffness)
    return noise


def _jerks(t: np.ndarray, at: np.ndarray, rng: np.random.Generator, size_range=(4e-3, 8e-3)) -> np.ndarray:
    """Involuntary jerks (4-8 mm by default) lasting about 0.15 s, centred on the samples ``at``."""
    noise = np.zeros((len(t), 3))
    for j in at:
        size = rng.uniform(*size_range)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        bump = np.exp(-0.5 * ((t - t[j]) / 0.04) ** 2)
        noise += size * bump[:, None] * direction
    return noise


def _course(
    t: np.ndarray, course: list, ideal: np.ndarray, stroke: np.ndarray, rng: np.random.Generator
) -> SyntheticDemonstration:
    """Stiffness from the accuracy zones, tremor and jerks on a course's ideal path."""
    zones = [z for _, z in course]
    # The zone of a stroke is the zone of the waypoint it goes to; blend over 0.3 s like a hand.
    target = np.array([ZONE_STIFFNESS[zones[i + 1]] for i in stroke])
    width = max(1, int(0.3 / (t[1] - t[0])))
    padded = np.pad(target, width, mode="edge")
    stiffness = np.clip(np.convolve(padded, np.ones(width) / width, "same")[width:-width], 0, 1)
    red = np.flatnonzero(stiffness > 0.8)
    margin = max(1, len(red) // 4)
    free_jerks = rng.choice(len(t), size=2, replace=False)
    # The jerk in a red zone is larger than rho_min, so the tube really constrains the spline.
    red_jerks = rng.choice(red[margin:-margin], size=1) if len(red) > 8 else np.array([], int)
    position = (
        ideal + _tremor(t, stiffness, rng) + _jerks(t, free_jerks, rng) + _jerks(t, red_jerks, rng, (6.5e-3, 8e-3))
    )
    jerk_idx = np.sort(np.concatenate([free_jerks, red_jerks]))
    return SyntheticDemonstration(t, position, stiffness, ideal, None, t[jerk_idx])


def obstacle_course(n_samples: int = 6000, duration: float = 60.0, seed: int = 0) -> SyntheticDemonstration:
    """The obstacle course with three accuracy zones and welding points (paper 000 Fig. 9).

    About 4.3 m of path (OBSTACLE_COURSE): a winding path that weaves through narrow gates with
    tight turns, then three welding points over obstacles, in about 56 s at the hand's own pace
    (scaled to ``duration``: shorter demonstrations are hurried). The weave and the turns are
    quicker than the smoothing spline of lambda = 1e-5 can follow at 100 Hz (it would cut them by
    several rho_min), so inside the high-accuracy zones the tolerance tube, not lambda, shapes the
    optimized spline. Two jerks fall anywhere and one inside a red (rho_min) zone.
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_samples)
    waypoints = np.array([w for w, _ in OBSTACLE_COURSE])
    # At the hand's own pace (about 56 s), resting 2.5 % of the time at both ends.
    rest = 0.025 * (t[-1] - t[0])
    ideal, stroke = _strokes(waypoints, t, _stroke_durations(waypoints), rest, OBSTACLE_COURSE_PAUSES)
    return _course(t, OBSTACLE_COURSE, ideal, stroke, rng)


def corner_course(n_samples: int = 2000, duration: float = 20.0, seed: int = 0) -> SyntheticDemonstration:
    """The compact course of sharp corners (CORNER_COURSE, about 1.6 m, three welding points).

    Ten even strokes stretched over ``duration`` (about 12 s at the hand's pace), with tremor,
    two jerks anywhere and one in a red zone: a small demonstration whose least-squares feasibility
    flips between neighbouring N, for tests and benchmarks. This was the obstacle-course sample's
    layout before the winding path.
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_samples)
    waypoints = np.array([w for w, _ in CORNER_COURSE])
    lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    durations = 0.6 + 4.0 * lengths / lengths.sum() * len(lengths) / 4.0
    ideal, stroke = _strokes(waypoints, t, durations, rest=None)
    return _course(t, CORNER_COURSE, ideal, stroke, rng)


def tilted_welding(n_samples: int = 3000, duration: float = 30.0, seed: int = 1) -> SyntheticDemonstration:
    """Tilted welding points with orientation (paper 000 Fig. 14): down-left tilted, back, mirrored."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_samples)
    home, left, right = (np.array(p) for p in TILTED_WELDING_POINTS.values())
    waypoints = np.array([home, left, home, right, home])
    # Four even strokes stretched over the whole demonstration (a slow, careful hand), short rests.
    lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    durations = 0.6 + 4.0 * lengths / lengths.sum() * len(lengths) / 4.0
    ideal, stroke = _strokes(waypoints, t, durations, rest=None)
    tilt = np.array([0.0, 0.5, 0.0, -0.5, 0.0])  # roll about x [rad] at each waypoint
    progress = np.linalg.norm(ideal - waypoints[stroke], axis=1) / np.linalg.norm(
        waypoints[stroke + 1] - waypoints[stroke], axis=1
    )
    roll = tilt[stroke] + progress * (tilt[stroke + 1] - tilt[stroke])
    at_point = np.minimum(np.linalg.norm(ideal - left, axis=1), np.linalg.norm(ideal - right, axis=1))
    stiffness = np.clip(1.0 - at_point / 0.06, 0.1, 0.9)
    jerk_idx = np.sort(rng.choice(len(t), size=2, replace=False))
    noise = _tremor(t, stiffness, rng) + _jerks(t, jerk_idx, rng)
    wobble = np.stack([np.sin(2 * np.pi * rng.uniform(8, 12) * t + rng.uniform(0, 6)) for _ in range(3)], 1)
    rotvec = np.stack([roll, np.zeros_like(roll), np.zeros_like(roll)], 1) + 0.004 * wobble * (1.2 - stiffness[:, None])
    base = Rotation.from_euler("x", np.pi)  # tool pointing down
    quat_xyzw = (Rotation.from_rotvec(rotvec) * base).as_quat()
    quaternion = quat_xyzw[:, [3, 0, 1, 2]]
    return SyntheticDemonstration(t, ideal + noise, stiffness, ideal, quaternion, t[jerk_idx])
