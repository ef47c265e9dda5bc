"""The file formats of shared/CONTRACT.md, and atomic writes.

Readers take text (what an upload or a file holds) and return the core's dataclasses; writers
never leave a half-written file: they write a temporary file beside the target, flush it to disk
and rename it over the target in one step.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.errors import DemonstrationError, InvalidParameterError, SignalError
from app.semg import Calibration, stiffness_at, stiffness_from_semg
from app.splines.bspline import BSpline
from app.splines.pipeline import Demonstration, sample_trajectory

__all__ = [
    "SemgRecording",
    "remove_stale_parts",
    "atomic_write_text",
    "parse_semg_csv",
    "read_calibration",
    "read_report_spline",
    "read_report_splines",
    "report_trajectory",
    "read_semg",
    "semg_csv",
    "semg_stiffness_for_demonstration",
    "parse_demonstration_csv",
    "read_demonstration",
    "trajectory_csv",
    "write_json",
]

MAX_ROWS = 2_000_000  # about 33 minutes at 1 kHz; larger files are refused, not loaded
_WRITE_PAUSE_S = float(os.environ.get("STUDIO_TEST_WRITE_PAUSE_S", "0") or 0)


def remove_stale_parts(folder: str | os.PathLike) -> int:
    """Delete the temporary files an interrupted save left behind; returns how many."""
    removed = 0
    for part in Path(folder).glob(".*.part"):
        part.unlink(missing_ok=True)
        removed += 1
    return removed


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write text to path so that readers see either the old file or the whole new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            half = len(text) // 2
            handle.write(text[:half])
            if _WRITE_PAUSE_S:  # fault injection for the crash test: a window in the middle of a save
                handle.flush()
                time.sleep(_WRITE_PAUSE_S)
            handle.write(text[half:])
            handle.flush()
            os.fsync(handle.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide recordings from other users
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def write_json(path: str | os.PathLike, data: dict) -> None:
    """Atomically write a JSON document."""
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def _table(text: str, what: str, header_optional: bool = False) -> tuple[list[str] | None, np.ndarray]:
    """Header and numeric body of a CSV text, with messages that name the offending cell."""
    if not text.strip():
        raise DemonstrationError(f"the {what} file is empty; it needs a header row and one row per sample")
    if "\x00" in text[:4096]:
        raise DemonstrationError(f"the {what} file is binary, not CSV text")
    sample = text[:4096]
    delimiter = ","
    if sample.count(",") == 0:
        for candidate in (";", "\t"):
            if candidate in sample:
                delimiter = candidate
                break
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    first = next(reader, [])
    header: list[str] | None = [h.strip().lower() for h in first]
    rows = []
    if header_optional and header and all(_is_number(h) for h in header):
        rows.append(first)  # no header: the first row is data
        header = None
    elif not header or all(not h for h in header):
        raise DemonstrationError(f"the {what} file has an empty header row")
    width = len(header) if header is not None else len(first)
    for number, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != width:
            raise DemonstrationError(
                f"row {number} of the {what} file has {len(row)} values but the header has {width} columns"
            )
        if len(rows) >= MAX_ROWS:
            raise DemonstrationError(f"the {what} file has more than {MAX_ROWS} rows; split it or downsample it")
        rows.append(row)
    if not rows:
        raise DemonstrationError(f"the {what} file has a header but no data rows")
    try:
        body = np.array(rows, dtype=float)
    except ValueError:
        names = header if header is not None else [f"column {k + 1}" for k in range(width)]
        for number, row in enumerate(rows, start=2 if header is not None else 1):
            for name, cell in zip(names, row, strict=True):
                try:
                    float(cell)
                except ValueError:
                    raise DemonstrationError(
                        f"row {number}, column {name!r} of the {what} file is {cell.strip()[:40]!r}, not a number"
                    ) from None
        raise
    return header, body


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_demonstration_csv(text: str) -> Demonstration:
    """A demonstration from CSV text (columns t, x, y, z; optional qw..qz, stiffness, tolerance)."""
    header, body = _table(text, "demonstration")
    index = {name: k for k, name in enumerate(header)}
    missing = [c for c in ("t", "x", "y", "z") if c not in index]
    if missing:
        raise DemonstrationError(
            f"the demonstration is missing column(s) {', '.join(missing)}; it needs t, x, y, z and "
            f"optionally qw, qx, qy, qz, stiffness, tolerance (found: {', '.join(header)})"
        )

    def column(*names: str) -> np.ndarray | None:
        if not all(n in index for n in names):
            if any(n in index for n in names):
                raise DemonstrationError(f"orientation needs all of {', '.join(names)}")
            return None
        return body[:, [index[n] for n in names]]

    quaternion = column("qw", "qx", "qy", "qz")
    stiffness = column("stiffness")
    tolerance = column("tolerance")
    return Demonstration(
        t=body[:, index["t"]],
        position=column("x", "y", "z"),
        quaternion=quaternion,
        stiffness=None if stiffness is None else stiffness[:, 0],
        tolerance=None if tolerance is None else tolerance[:, 0],
    )


def read_demonstration(path: str | os.PathLike) -> Demonstration:
    """Read a demonstration CSV file."""
    return parse_demonstration_csv(_read_text(path, "a demonstration"))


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
    return _csv(columns)


def trajectory_csv(columns: dict[str, np.ndarray]) -> str:
    """The trajectory CSV text (shared/CONTRACT.md) of sampled trajectory columns."""
    return _csv(columns)


def semg_csv(t: np.ndarray, signal: np.ndarray) -> str:
    """The sEMG CSV text (t, ch1..chN) of a recording, at 6 significant digits."""
    columns = {"t": t} | {f"ch{k + 1}": signal[:, k] for k in range(signal.shape[1])}
    return _csv(columns, ["%.10g"] + ["%.6g"] * signal.shape[1])


def _csv(columns: dict[str, np.ndarray], fmt: str | list[str] = "%.17g") -> str:
    names = list(columns)
    matrix = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    buffer = io.StringIO()
    buffer.write(",".join(names) + "\n")
    np.savetxt(buffer, matrix, delimiter=",", fmt=fmt)
    return buffer.getvalue()


@dataclass(frozen=True)
class SemgRecording:
    """A raw sEMG recording.

    Attributes:
        t: Shape (n,), sample times [s].
        signal: Shape (n, channels), raw values in the device's unit.
        rate_hz: sampling rate [Hz].
        channel_names: the column names.
    """

    t: np.ndarray
    signal: np.ndarray
    rate_hz: float
    channel_names: list[str]


_TIME_NAMES = ("t", "time", "timestamp", "time_s")


def parse_semg_csv(text: str, rate_hz: float | None = None) -> SemgRecording:
    """An sEMG recording from CSV text: with or without header, with or without a time column.

    Without a time column the rate must be given. Any number of channels >= 1 is accepted.
    """
    try:
        header, body = _table(text, "sEMG", header_optional=True)
    except DemonstrationError as error:
        raise SignalError(str(error)) from None
    names = header if header is not None else [f"ch{k + 1}" for k in range(body.shape[1])]
    time_columns = [k for k, name in enumerate(names) if name in _TIME_NAMES]
    channels = [k for k in range(len(names)) if k not in time_columns]
    if not channels:
        raise SignalError("the sEMG file has a time column but no channel columns; it needs at least one channel")
    if body.shape[0] < 2:
        raise SignalError(f"the sEMG file has {body.shape[0]} sample; it needs many (1 kHz is usual)")
    if time_columns:
        t = body[:, time_columns[0]]
        if not np.isfinite(t).all():
            raise SignalError("the sEMG time column holds NaN or inf")
        steps = np.diff(t)
        if np.any(steps <= 0):
            j = int(np.argmax(steps <= 0)) + 1
            raise SignalError(f"sEMG times must increase, but row {j + 1} has t = {t[j]:g} after {t[j - 1]:g}")
        step = float(np.median(steps))
        if np.max(np.abs(steps - step)) > 0.5 * step:
            raise SignalError("the sEMG samples are not evenly spaced in time; resample the recording to a fixed rate")
        measured = float(np.round(1.0 / step, 6))  # the rate as written, without rounding noise
        rate = measured if rate_hz is None else float(rate_hz)
    else:
        if rate_hz is None:
            raise SignalError("the sEMG file has no t column; give its sampling rate (--semg-rate HZ)")
        rate = float(rate_hz)
        if not np.isfinite(rate) or rate <= 0:
            raise InvalidParameterError(f"the sEMG rate must be > 0 Hz, got {rate_hz}")
        t = np.arange(body.shape[0]) / rate
    return SemgRecording(t, body[:, channels], rate, [names[k] for k in channels])


def read_semg(path: str | os.PathLike, rate_hz: float | None = None) -> SemgRecording:
    """Read an sEMG CSV file."""
    return parse_semg_csv(_read_text(path, "an sEMG recording"), rate_hz)


def read_calibration(path: str | os.PathLike) -> Calibration:
    """Read a calibration JSON file."""
    try:
        data = json.loads(_read_text(path, "a calibration"))
    except json.JSONDecodeError as error:
        raise InvalidParameterError(f"{path} is not valid JSON: {error.msg} at line {error.lineno}") from None
    return Calibration.from_dict(data)


def _read_text(path: str | os.PathLike, what: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DemonstrationError(f"{path} is not UTF-8 text; {what} is a CSV or JSON file") from None
    except OSError as error:
        raise DemonstrationError(f"cannot read {path}: {error.strerror}") from None


def semg_stiffness_for_demonstration(
    demo: Demonstration, recording: SemgRecording, calibration: Calibration
) -> Demonstration:
    """The demonstration with its stiffness taken from an sEMG recording on the same clock."""
    sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration)
    at_samples = stiffness_at(recording.t, sigma, demo.t)
    return Demonstration(demo.t, demo.position, demo.quaternion, stiffness=at_samples)


def read_report_splines(path: str | os.PathLike) -> tuple[BSpline, tuple[BSpline, np.ndarray] | None]:
    """The optimized position spline and, if any, the orientation spline and reference of a report."""
    try:
        data = json.loads(_read_text(path, "an optimization report"))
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
