"""Drawing helpers for the 3D scene: the one colour map, named colours, the tolerance tube, glyphs.

Colour means one thing in the whole studio: how precise the path must be there. The demonstration
is coloured by the stiffness sigma, the tube by its tolerance rho mapped back to the same scale
(rho_min, the narrowest, at sigma = 1), and the task's accuracy zones use the same ends: blue is
relaxed (wide tolerance), amber intermediate, red stiff (narrow tolerance). The three splines and
the other overlays have their own colours, none of them on that scale.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from app.splines.constraints import cylinder_frames, never_moves

__all__ = [
    "COLOURS",
    "PRECISION_STOPS",
    "box_glyphs",
    "colormap",
    "cylinder_glyphs",
    "decimate",
    "precision_of_tolerance",
    "rpy_to_wxyz",
    "tube_mesh",
    "wxyz_from_matrix",
]

PRECISION_STOPS = np.array([[40, 90, 230], [240, 180, 0], [220, 30, 30]], float)  # relaxed, middle, stiff
_STOPS = PRECISION_STOPS

# Every other colour of the scene, by what it shows (RGB 0-255).
COLOURS = {
    "approximating": (150, 70, 220),  # violet: lambda = 0 spline of the minimum-N search
    "smoothing": (90, 90, 90),  # grey: unconstrained smoothing spline
    "constrained": (20, 160, 60),  # green: the optimized (constrained) spline
    "compare": (0, 170, 200),  # cyan: an earlier optimization overlaid
    "out_of_reach": (255, 0, 255),  # magenta: samples the Panda cannot reach
    "collision": (230, 20, 20),  # red: where an export first collides (with the Panda itself or the table)
    "trail": (20, 20, 20),  # near black: the take being recorded
    "eds": (140, 70, 20),  # brown: Euclidean distance singularities of the guide path
    "reference": (20, 200, 120),  # the guidance reference point mu(s)
    "zone_free": (150, 150, 150),  # the task's waypoints without an accuracy zone
}


def precision_of_tolerance(rho: np.ndarray, rho_min: float, rho_max: float) -> np.ndarray:
    """rho mapped to the stiffness scale: 1 at rho_min (narrowest), 0 at rho_max; shape of rho."""
    return (rho_max - np.asarray(rho, dtype=float)) / max(rho_max - rho_min, 1e-12)


def colormap(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """The precision colour map: blue (low) through amber to red (high), shape (n, 3) uint8."""
    x = np.clip((np.asarray(values, dtype=float) - low) / max(high - low, 1e-12), 0, 1) * 2
    k = np.minimum(x.astype(int), 1)
    frac = (x - k)[:, None]
    return (_STOPS[k] + (_STOPS[k + 1] - _STOPS[k]) * frac).astype(np.uint8)


def wxyz_from_matrix(rotation: np.ndarray) -> np.ndarray:
    xyzw = Rotation.from_matrix(rotation).as_quat()
    return xyzw[[3, 0, 1, 2]]


def rpy_to_wxyz(rpy: np.ndarray) -> np.ndarray:
    xyzw = Rotation.from_euler("xyz", rpy).as_quat()
    return xyzw[[3, 0, 1, 2]]


def decimate(n: int, limit: int, *series: np.ndarray) -> np.ndarray:
    """At most about ``limit`` indices of n samples for drawing, the extremes of each series kept.

    The samples are cut into equal bins; each bin gives the index of the smallest and of the largest
    value of every series (a narrow spot of the tube, a peak of the speed), and the first and last
    samples are always kept. Without series, one index per bin. Sorted, unique; all of them when
    n <= limit.
    """
    if n <= limit:
        return np.arange(n)
    per_bin = 2 * len(series) or 1
    bins = max(1, (limit - 2) // per_bin)
    width = -(-n // bins)  # ceil: bins of equal width, the last one padded
    starts = np.arange(0, n, width)
    if not series:
        return np.unique(np.r_[starts, n - 1])
    picked = [np.array([0, n - 1])]
    for values in series:
        values = np.asarray(values, float)
        padded = np.full(len(starts) * width, np.nan)
        padded[:n] = np.where(np.isfinite(values), values, np.nan)
        rows = padded.reshape(len(starts), width)
        for extreme in (np.fmin, np.fmax):  # nan-aware: the padding and non-finite values are never picked
            filled = np.where(np.isnan(rows), np.inf if extreme is np.fmin else -np.inf, rows)
            arg = filled.argmin(axis=1) if extreme is np.fmin else filled.argmax(axis=1)
            picked.append(starts + arg)
    return np.unique(np.minimum(np.concatenate(picked), n - 1))


def tube_mesh(
    points: np.ndarray, radius: np.ndarray, rho_min: float, rho_max: float, sides: int = 14, limit: int = 900
):
    """A tube of radius rho_j around the samples, coloured by precision (a trimesh with vertex colours).

    Args:
        points: Shape (n, 3), the samples [m].
        radius: Shape (n,), rho_j [m].
        rho_min, rho_max: the tolerance limits [m], the ends of the colour scale.
    """
    import trimesh

    idx = decimate(len(points), limit, radius)
    p, r = points[idx], radius[idx]
    if never_moves(p):  # a hand held still: no tangent to put rings across (no tube is drawn)
        return None
    frames = cylinder_frames(p)
    normals, binormals = frames[1], frames[2]
    angles = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.cos(angles)[None, :, None] * normals[:, None, :] + np.sin(angles)[None, :, None] * binormals[:, None, :]
    vertices = (p[:, None, :] + r[:, None, None] * ring).reshape(-1, 3)
    faces = []
    for i in range(len(p) - 1):
        a, b = i * sides, (i + 1) * sides
        for j in range(sides):
            k = (j + 1) % sides
            faces.append([a + j, b + j, b + k])
            faces.append([a + j, b + k, a + k])
    colours = colormap(precision_of_tolerance(np.repeat(r, sides), rho_min, rho_max), 0.0, 1.0)
    rgba = np.c_[colours, np.full(len(colours), 90, np.uint8)]
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=False)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=rgba)
    return mesh


def box_glyphs(points: np.ndarray, radius: np.ndarray, rho_min: float, rho_max: float, limit: int = 300):
    """Positions, scales (2 rho) and colours of axis-aligned boxes at a subset of the samples (narrowest kept)."""
    idx = decimate(len(points), limit, radius)
    colours = colormap(precision_of_tolerance(radius[idx], rho_min, rho_max), 0.0, 1.0)
    return points[idx], np.repeat(2 * radius[idx, None], 3, axis=1), colours


def cylinder_glyphs(
    points: np.ndarray,
    radius: np.ndarray,
    rho_min: float,
    rho_max: float,
    limit: int = 300,
    orientations: np.ndarray | None = None,
):
    """Positions, orientations (axis along the tangent), radii and colours of cylinders (narrowest kept).

    Args:
        orientations: Shape (n, 4), :func:`cylinder_orientations` of the points, if already known.
    """
    idx = decimate(len(points), limit, radius)
    wxyz = (orientations if orientations is not None else cylinder_orientations(points))[idx]
    colours = colormap(precision_of_tolerance(radius[idx], rho_min, rho_max), 0.0, 1.0)
    return points[idx], wxyz, radius[idx], colours


def cylinder_orientations(points: np.ndarray) -> np.ndarray:
    """Shape (n, 4) wxyz: the rotation of a cylinder mesh (axis z) onto each sample's tangent."""
    frames = cylinder_frames(points)
    matrices = np.stack([frames[1], frames[2], frames[0]], axis=2)  # columns: normal, binormal, tangent
    xyzw = Rotation.from_matrix(matrices).as_quat()
    return xyzw[:, [3, 0, 1, 2]]
