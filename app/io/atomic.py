"""Atomic writes: a reader sees either the old file or the whole new one, never a part.

A file is written to a temporary name beside its target, flushed to disk, and renamed over the
target in one step; the folder is then flushed so the rename survives a power cut. Temporary
files left by a crash (``.NAME.*.part``) are removed by :func:`remove_stale_parts`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["PRIVATE", "atomic_write_bytes", "atomic_write_text", "remove_stale_parts", "write_json"]

PRIVATE = 0o600  # readable by the owner only: sEMG and demonstrations are biometric data


def remove_stale_parts(folder: str | os.PathLike) -> int:
    """Delete the temporary files an interrupted save left behind; returns how many."""
    removed = 0
    for part in Path(folder).glob(".*.part"):
        part.unlink(missing_ok=True)
        removed += 1
    return removed


def _write(handle, text: str) -> None:
    """Write the text to an open file (one place, so a test can slow it down to crash mid-save)."""
    handle.write(text)


def atomic_write_text(path: str | os.PathLike, text: str, mode: int | None = None) -> None:
    """Write text to path so that readers see either the old file or the whole new one.

    Args:
        path: the target file.
        text: its new content.
        mode: permission bits; None gives what the user's umask allows (0o666 & ~umask),
            PRIVATE gives the owner alone.
    """
    _atomic_write(path, mode, lambda handle: _write(handle, text), {"mode": "w", "encoding": "utf-8", "newline": ""})


def atomic_write_bytes(path: str | os.PathLike, data: bytes, mode: int | None = None) -> None:
    """Write bytes (an MCAP file) to path atomically, as atomic_write_text does for text."""
    _atomic_write(path, mode, lambda handle: handle.write(data), {"mode": "wb"})


def _atomic_write(path: str | os.PathLike, mode: int | None, write, open_args: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, **open_args) as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def json_ready(value):
    """JSON-ready: numpy scalars and arrays to Python, non-finite floats to None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(path: str | os.PathLike, data: dict, mode: int | None = None) -> None:
    """Atomically write a JSON document."""
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n", mode)
