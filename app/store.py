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
from pathlib import Path

import numpy as np

from app.errors import DemonstrationError
from app.splines.pipeline import Demonstration

__all__ = [
    "atomic_write_text",
    "parse_demonstration_csv",
    "read_demonstration",
    "trajectory_csv",
    "write_json",
]

MAX_ROWS = 2_000_000  # about 33 minutes at 1 kHz; larger files are refused, not loaded


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write text to path so that readers see either the old file or the whole new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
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


def _table(text: str, what: str) -> tuple[list[str], np.ndarray]:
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
    header = [h.strip().lower() for h in next(reader)]
    if not header or all(not h for h in header):
        raise DemonstrationError(f"the {what} file has an empty header row")
    rows = []
    for number, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise DemonstrationError(
                f"row {number} of the {what} file has {len(row)} values but the header has {len(header)} columns"
            )
        if len(rows) >= MAX_ROWS:
            raise DemonstrationError(f"the {what} file has more than {MAX_ROWS} rows; split it or downsample it")
        rows.append(row)
    if not rows:
        raise DemonstrationError(f"the {what} file has a header but no data rows")
    try:
        body = np.array(rows, dtype=float)
    except ValueError:
        for number, row in enumerate(rows, start=2):
            for name, cell in zip(header, row, strict=True):
                try:
                    float(cell)
                except ValueError:
                    raise DemonstrationError(
                        f"row {number}, column {name!r} of the {what} file is {cell.strip()[:40]!r}, not a number"
                    ) from None
        raise
    return header, body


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
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DemonstrationError(f"{path} is not UTF-8 text; a demonstration is a CSV file") from None
    except OSError as error:
        raise DemonstrationError(f"cannot read {path}: {error.strerror}") from None
    return parse_demonstration_csv(text)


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


def _csv(columns: dict[str, np.ndarray]) -> str:
    names = list(columns)
    matrix = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    buffer = io.StringIO()
    buffer.write(",".join(names) + "\n")
    np.savetxt(buffer, matrix, delimiter=",", fmt="%.17g")
    return buffer.getvalue()
