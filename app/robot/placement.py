"""Placement of a demonstration in the robot's base frame: a rotation about z, then a translation.

A point p of the demonstration is placed at R_z(yaw) p + translation; a tool orientation R at
R_z(yaw) R; velocities and accelerations are rotated by R_z(yaw). The identity placement leaves
the demonstration where it was recorded (its coordinates are already in the base frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidParameterError
from app.parameters import parse_number

__all__ = ["MAX_TRANSLATION_M", "MAX_YAW_DEG", "Placement"]

MAX_TRANSLATION_M = 10.0  # [m] from the base: farther is no place for a demonstration of a Panda
MAX_YAW_DEG = 360.0  # [deg]: a larger angle is the same turn written another way (or a typing mistake)


@dataclass(frozen=True)
class Placement:
    """Where the demonstration goes in the robot's base frame.

    Attributes:
        translation: (x, y, z) [m], added after the rotation.
        yaw_deg: rotation about the base z axis [degree].
    """

    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        try:
            values = tuple(parse_number(v) for v in self.translation)
            yaw = parse_number(self.yaw_deg)
        except (TypeError, ValueError):
            raise InvalidParameterError(
                f"a placement is 3 coordinates [m] and a yaw [deg], got {self.translation!r}, {self.yaw_deg!r}"
            ) from None
        if len(values) != 3 or not all(np.isfinite(values)) or not np.isfinite(yaw):
            raise InvalidParameterError(
                "a placement is 3 finite coordinates [m] and a finite yaw [deg], "
                f"got {self.translation}, {self.yaw_deg}"
            )
        if max(abs(v) for v in values) > MAX_TRANSLATION_M:
            raise InvalidParameterError(
                f"a placement translation must be within {MAX_TRANSLATION_M:g} m of the base, got {values}"
            )
        if abs(yaw) > MAX_YAW_DEG:
            raise InvalidParameterError(
                f"a placement's yaw must be in [-{MAX_YAW_DEG:g}, {MAX_YAW_DEG:g}] deg, got {yaw:g}"
            )
        object.__setattr__(self, "translation", values)
        object.__setattr__(self, "yaw_deg", yaw)

    @classmethod
    def parse(cls, text: str | None) -> Placement:
        """From "X,Y,Z" or "X,Y,Z,YAW_DEG" [m, m, m, degree] (the command line's --place)."""
        if text is None or not str(text).strip():
            return cls()
        parts = [p.strip() for p in str(text).split(",")]
        try:
            values = [parse_number(p) for p in parts]
        except ValueError:
            raise InvalidParameterError(
                f"the placement must be X,Y,Z[,YAW_DEG] numbers [m, m, m, deg], got {str(text)[:60]!r}"
            ) from None
        if len(values) not in (3, 4):
            raise InvalidParameterError(
                f"the placement must be X,Y,Z[,YAW_DEG] (3 or 4 numbers), got {len(values)}: {str(text)[:60]!r}"
            )
        return cls(tuple(values[:3]), values[3] if len(values) == 4 else 0.0)

    @classmethod
    def from_value(cls, value) -> Placement:
        """From None, a Placement, a "X,Y,Z[,YAW]" string, a [x, y, z(, yaw)] list or a mapping
        {"translation": [x, y, z], "yaw_deg": yaw} (the HTTP request and the recording's metadata)."""
        if value is None or isinstance(value, Placement):
            return value or cls()
        if isinstance(value, str):
            return cls.parse(value)
        if isinstance(value, dict):
            unknown = set(value) - {"translation", "yaw_deg", "x", "y", "z"}
            if unknown:
                raise InvalidParameterError(
                    f"unknown placement keys {sorted(unknown)}; valid: translation [x, y, z] [m], yaw_deg"
                )
            translation = value.get("translation", [value.get(k, 0.0) for k in ("x", "y", "z")])
            if not isinstance(translation, list | tuple):
                raise InvalidParameterError(f"a placement's translation is [x, y, z] [m], got {translation!r}")
            return cls(tuple(translation), value.get("yaw_deg", 0.0))
        try:
            values = [parse_number(v) for v in value]
        except (TypeError, ValueError):
            raise InvalidParameterError(
                f"a placement is [x, y, z] or [x, y, z, yaw_deg], got {str(value)[:60]}"
            ) from None
        if len(values) not in (3, 4):
            raise InvalidParameterError(f"a placement is [x, y, z] or [x, y, z, yaw_deg], got {len(values)} numbers")
        return cls(tuple(values[:3]), values[3] if len(values) == 4 else 0.0)

    @property
    def is_identity(self) -> bool:
        return self.yaw_deg == 0.0 and self.translation == (0.0, 0.0, 0.0)

    @property
    def rotation(self) -> np.ndarray:
        """R_z(yaw), shape (3, 3)."""
        c, s = np.cos(np.deg2rad(self.yaw_deg)), np.sin(np.deg2rad(self.yaw_deg))
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def points(self, positions: np.ndarray) -> np.ndarray:
        """Placed positions, shape (k, 3) [m]."""
        if self.is_identity:
            return np.asarray(positions, dtype=float)
        return np.asarray(positions, dtype=float) @ self.rotation.T + np.asarray(self.translation)

    def vectors(self, vectors: np.ndarray) -> np.ndarray:
        """Rotated free vectors (velocities, accelerations, angular velocities), shape (k, 3)."""
        if self.yaw_deg == 0.0:
            return np.asarray(vectors, dtype=float)
        return np.asarray(vectors, dtype=float) @ self.rotation.T

    def rotations(self, rotations: np.ndarray) -> np.ndarray:
        """Placed orientations R_z R, shape (k, 3, 3)."""
        if self.yaw_deg == 0.0:
            return np.asarray(rotations, dtype=float)
        return np.einsum("ij,kjl->kil", self.rotation, np.asarray(rotations, dtype=float))

    def quaternions(self, quaternions: np.ndarray) -> np.ndarray:
        """Placed unit quaternions (w, x, y, z), shape (k, 4): q_z(yaw) * q."""
        if self.yaw_deg == 0.0:
            return np.asarray(quaternions, dtype=float)
        half = 0.5 * np.deg2rad(self.yaw_deg)
        w0, z0 = np.cos(half), np.sin(half)
        w, x, y, z = np.asarray(quaternions, dtype=float).T
        return np.c_[w0 * w - z0 * z, w0 * x - z0 * y, w0 * y + z0 * x, w0 * z + z0 * w]

    def to_dict(self) -> dict:
        """{"translation": [x, y, z], "yaw_deg": yaw}, as saved with a recording."""
        return {"translation": list(self.translation), "yaw_deg": self.yaw_deg}
