"""Parsed recordings kept in memory: each file read, parsed and filtered once per version.

A :class:`ParsedCache` maps a key (a recording and what was derived from it) to a value together
with the *version* of the files it came from (their size, modification time and inode). A lookup
with another version is a miss: a file that changed is parsed again, a deleted one is dropped. The
cache is bounded by bytes (the arrays a value holds), least recently used first, and counts what it
parsed, so tests can prove that the live sliders never parse a file again.

Core-free: plain values, numpy and a lock.
"""

from __future__ import annotations

import dataclasses
import os
import threading
from collections import Counter, OrderedDict
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CACHE_BYTES", "ParsedCache", "file_version", "nbytes"]

CACHE_BYTES = 512 * 2**20  # parsed recordings kept in memory (a 57,000-sample take with its sEMG is ~60 MB)


def file_version(path: Path) -> tuple[int, int, int] | None:
    """(size, mtime_ns, inode) of a file, or None when it does not exist: any rewrite changes it."""
    try:
        status = os.stat(path)
    except FileNotFoundError:
        return None
    return (status.st_size, status.st_mtime_ns, status.st_ino)


def nbytes(value: Any, _depth: int = 0) -> int:
    """The bytes of the numpy arrays a value holds (dataclasses, tuples, lists and dicts are walked)."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if _depth > 4 or value is None or isinstance(value, str | int | float | bool):
        return 64
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return 64 + sum(nbytes(getattr(value, f.name), _depth + 1) for f in dataclasses.fields(value))
    if isinstance(value, dict):
        return 64 + sum(nbytes(v, _depth + 1) for v in value.values())
    if isinstance(value, list | tuple):
        return 64 + sum(nbytes(v, _depth + 1) for v in value)
    return 64


class ParsedCache:
    """Values derived from files, by key and file version, bounded in bytes (least recently used first).

    Args:
        max_bytes: the most bytes kept; a value larger than this is returned but not kept.

    Attributes:
        parses: how many values were computed, by kind (the first element of the key).
    """

    def __init__(self, max_bytes: int = CACHE_BYTES) -> None:
        self.max_bytes = max_bytes
        self.parses: Counter[str] = Counter()
        self._entries: OrderedDict[Hashable, tuple[Hashable, Any, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self._building: dict[Hashable, threading.Lock] = {}

    @property
    def size_bytes(self) -> int:
        with self._lock:
            return self._bytes

    def get(self, key: tuple, version: Hashable, build: Callable[[], Any]) -> Any:
        """The value of ``key`` at ``version``: kept, or ``build()`` (once, even when asked from several threads)."""
        with self._lock:
            hit = self._hit(key, version)
            if hit is not None:
                return hit[0]
            gate = self._building.setdefault(key, threading.Lock())
        with gate:  # a second caller of the same key waits for the first one's value
            with self._lock:
                hit = self._hit(key, version)
                if hit is not None:
                    return hit[0]
            value = build()
            size = nbytes(value)
            with self._lock:
                self.parses[str(key[0])] += 1
                self._drop(key)
                if size <= self.max_bytes:
                    self._entries[key] = (version, value, size)
                    self._bytes += size
                    while self._bytes > self.max_bytes:
                        self._drop(next(iter(self._entries)))
                self._building.pop(key, None)
        return value

    def _hit(self, key, version) -> tuple[Any] | None:
        entry = self._entries.get(key)
        if entry is None:
            return None
        if entry[0] != version:  # the file changed or was deleted: what was derived from it goes
            self._drop(key)
            return None
        self._entries.move_to_end(key)
        return (entry[1],)

    def _drop(self, key) -> None:
        entry = self._entries.pop(key, None)
        if entry is not None:
            self._bytes -= entry[2]

    def forget(self, recording_id: str) -> None:
        """Drop everything derived from one recording (it was deleted)."""
        with self._lock:
            for key in [k for k in self._entries if len(k) > 1 and k[1] == recording_id]:
                self._drop(key)
