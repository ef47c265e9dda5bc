"""The demonstration CSV (docs/formats.md): t, x, y, z, optional qw..qz, stiffness or tolerance,
tolerance_x, tolerance_y, tolerance_z (per-axis box tolerances) and weight (w_j of eq. 5)."""

from __future__ import annotations

import os

import numpy as np

from app.demonstration import Demonstration
from app.errors import DemonstrationError
from app.io.table import check_times, csv_text, numeric_table, read_text

__all__ = ["demonstration_csv", "parse_demonstration_csv", "read_demonstration"]

_OPTIONAL = "qw, qx, qy, qz, stiffness, tolerance, tolerance_x, tolerance_y, tolerance_z, weight"


def parse_demonstration_csv(text: str) -> Demonstration:
    """A demonstration from CSV text (columns t, x, y, z; optional qw..qz, stiffness, tolerance,
    tolerance_x..tolerance_z, weight)."""
    header, body = numeric_table(text, "demonstration")
    index = {name: k for k, name in enumerate(header)}
    missing = [c for c in ("t", "x", "y", "z") if c not in index]
    if missing:
        raise DemonstrationError(
            f"the demonstration is missing column(s) {', '.join(missing)}; it needs t, x, y, z and "
            f"optionally {_OPTIONAL} (found: {', '.join(header)[:200]})"
        )

    def column(*names: str, what: str = "orientation") -> np.ndarray | None:
        if not all(n in index for n in names):
            if any(n in index for n in names):
                raise DemonstrationError(f"{what} needs all of {', '.join(names)}")
            return None
        return body[:, [index[n] for n in names]]

    quaternion = column("qw", "qx", "qy", "qz")
    stiffness = column("stiffness")
    tolerance = column("tolerance")
    axis_tolerance = column("tolerance_x", "tolerance_y", "tolerance_z", what="a per-axis tolerance")
    weight = column("weight")
    check_times(body[:, index["t"]], "demonstration")
    return Demonstration(
        t=body[:, index["t"]],
        position=column("x", "y", "z"),
        quaternion=quaternion,
        stiffness=None if stiffness is None else stiffness[:, 0],
        tolerance=None if tolerance is None else tolerance[:, 0],
        axis_tolerance=axis_tolerance,
        weight=None if weight is None else weight[:, 0],
    )


def read_demonstration(path: str | os.PathLike) -> Demonstration:
    """Read a demonstration CSV file."""
    return parse_demonstration_csv(read_text(path, "a demonstration"))


def demonstration_csv(demo: Demonstration) -> str:
    """The demonstration CSV text of a demonstration."""
    columns = {"t": demo.t, "x": demo.position[:, 0], "y": demo.position[:, 1], "z": demo.position[:, 2]}
    if demo.quaternion is not None:
        for k, name in enumerate(("qw", "qx", "qy", "qz")):
            columns[name] = demo.quaternion[:, k]
    if demo.stiffness is not None:
        columns["stiffness"] = demo.stiffness
    if demo.tolerance is not None:
        columns["tolerance"] = demo.tolerance
    if demo.axis_tolerance is not None:
        for k, name in enumerate(("tolerance_x", "tolerance_y", "tolerance_z")):
            columns[name] = demo.axis_tolerance[:, k]
    if demo.weight is not None:
        columns["weight"] = demo.weight
    return csv_text(columns)
