"""Drawing helpers for the 3D scene: colours, the tolerance tube, constraint glyphs, the robot meshes."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from app.splines.constraints import cylinder_frames

__all__ = ["box_glyphs", "colormap", "cylinder_glyphs", "rpy_to_wxyz", "tube_mesh", "wxyz_from_matrix"]

_STOPS = np.array([[40, 90, 230], [240, 180, 0], [220, 30, 30]], float)


def colormap(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """Blue (low) through amber to red (high), shape (n, 3) uint8."""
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


def _stride(n: int, limit: int) -> int:
    return max(1, int(np.ceil(n / limit)))


def tube_mesh(points: np.ndarray, radius: np.ndarray, sides: int = 14, limit: int = 900):
    """A tube of radius rho_j around the samples, coloured by rho (a trimesh with vertex colours)."""
    import trimesh

    step = _stride(len(points), limit)
    idx = np.r_[np.arange(0, len(points), step), len(points) - 1]
    idx = np.unique(idx)
    p, r = points[idx], radius[idx]
    frames = cylinder_frames(p) if len(p) > 1 else None
    if frames is None:
        return None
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
    colours = colormap(np.repeat(r, sides), float(radius.min()), float(radius.max()) + 1e-12)
    rgba = np.c_[colours, np.full(len(colours), 90, np.uint8)]
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=False)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=rgba)
    return mesh


def box_glyphs(points: np.ndarray, radius: np.ndarray, limit: int = 300):
    """Positions, scales (2 rho) and colours of axis-aligned boxes at a subset of the samples."""
    step = _stride(len(points), limit)
    idx = np.arange(0, len(points), step)
    return points[idx], np.repeat(2 * radius[idx, None], 3, axis=1), colormap(radius[idx], radius.min(), radius.max())


def cylinder_glyphs(points: np.ndarray, radius: np.ndarray, limit: int = 300):
    """Positions, orientations (axis along the tangent), radii and colours of cylinders."""
    step = _stride(len(points), limit)
    idx = np.arange(0, len(points), step)
    frames = cylinder_frames(points)
    wxyz = []
    for j in idx:
        # The cylinder mesh's axis is z: rotate z onto the tangent.
        R = np.stack([frames[1, j], frames[2, j], frames[0, j]], axis=1)
        wxyz.append(wxyz_from_matrix(R))
    return points[idx], np.array(wxyz), radius[idx], colormap(radius[idx], radius.min(), radius.max())
