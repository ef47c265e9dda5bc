"""Reading an optimization report back (docs/formats.md), and the trajectory CSV."""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from app.demonstration import Demonstration
from app.errors import InvalidParameterError
from app.io.table import csv_text, read_text
from app.splines.bspline import BSpline
from app.splines.sampling import sample_trajectory

__all__ = [
    "ReportResult",
    "read_report_result",
    "read_report_spline",
    "read_report_splines",
    "report_trajectory",
    "trajectory_csv",
    "trajectory_csv_chunks",
]


def trajectory_csv(columns: dict[str, np.ndarray]) -> str:
    """The trajectory CSV text (docs/formats.md) of sampled trajectory columns."""
    return csv_text(columns)


def trajectory_csv_chunks(blocks: Iterable[dict[str, np.ndarray]]) -> Iterator[bytes]:
    """The same CSV as :func:`trajectory_csv`, as bytes, one block of rows at a time (the header first).

    Args:
        blocks: consecutive blocks of the trajectory's columns (the same names in each).

    The memory it takes is one block's, however many rows the file has.
    """
    names = None
    for columns in blocks:
        buffer = io.BytesIO()  # bytes all along (a StringIO holds 4 bytes a character)
        if names is None:
            names = list(columns)
            buffer.write((",".join(names) + "\n").encode("ascii"))
        matrix = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
        np.savetxt(buffer, matrix, delimiter=",", fmt="%.17g")  # the format of csv_text
        yield buffer.getvalue()
    if names is None:
        raise ValueError("a trajectory CSV needs at least one block of rows")


def read_report_splines(path: str | os.PathLike) -> tuple[BSpline, tuple[BSpline, np.ndarray] | None]:
    """The optimized position spline and, if any, the orientation spline and reference of a report."""
    try:
        data = json.loads(read_text(path, "an optimization report"))
        position = _report_spline(data)
        orientation = None
        if isinstance(data.get("orientation"), dict):
            part = data["orientation"]
            reference = np.asarray(part["reference_quaternion_wxyz"], dtype=float)
            orientation = (_report_spline(part), reference / np.linalg.norm(reference))
    except json.JSONDecodeError as error:
        raise InvalidParameterError(f"{path} is not valid JSON: {error.msg} at line {error.lineno}") from None
    except (KeyError, TypeError, ValueError, AttributeError):
        raise InvalidParameterError(
            f"{path} is not an optimization report: it needs degree and control_points rows of [x, y, z]"
        ) from None
    return position, orientation


def _report_spline(data: dict) -> BSpline:
    points = np.asarray(data["control_points"], dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or not np.isfinite(points).all():
        raise ValueError("control points")
    return BSpline(points, int(data.get("degree", 3)))


def read_report_spline(path: str | os.PathLike) -> BSpline:
    """The optimized position spline of an optimization report JSON."""
    return read_report_splines(path)[0]


def report_trajectory(path: str | os.PathLike, demo: Demonstration, times: np.ndarray | None = None) -> dict:
    """Trajectory columns of a report's splines along a demonstration's timing."""
    position, orientation = read_report_splines(path)
    return sample_trajectory(demo.t[0], demo.duration, position, orientation, demo.t if times is None else times)


@dataclass(frozen=True)
class _Spline:
    spline: BSpline


@dataclass(frozen=True)
class _Orientation:
    result: _Spline
    reference: np.ndarray


@dataclass(frozen=True)
class ReportResult:
    """A report's optimized splines with their demonstration, in the shape of an optimization result
    (``position.spline``, ``orientation.result.spline`` and ``.reference``, ``demonstration``), so
    that a saved report exports and executes as the optimization that wrote it (app.robot)."""

    position: _Spline
    orientation: _Orientation | None
    demonstration: Demonstration


def read_report_result(path: str | os.PathLike, demo: Demonstration) -> ReportResult:
    """The optimization result a report describes, along its demonstration's timing."""
    position, orientation = read_report_splines(path)
    turned = None if orientation is None else _Orientation(_Spline(orientation[0]), orientation[1])
    return ReportResult(_Spline(position), turned, demo)
