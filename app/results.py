"""What the studio keeps in memory between requests: optimization results and what was derived from them.

:class:`ResultStore` keeps the results by id, in two pools:
- a result given to an HTTP caller (``origin="api"``) stays downloadable for at least
  ``keep_s`` (10 minutes) after it was made, and after that while it is among its recording's
  latest HISTORY_LENGTH results; all of them together hold at most ``max_bytes``, oldest first
  beyond that;
- the 3D scene's own results (``origin="scene"``: every slider move makes one) are kept while they
  are among their recording's HISTORY_LENGTH latest scene results, within ``scene_bytes``; they
  never evict a caller's.
Deleting a recording drops its results. One lookup by id finds a result of either pool.

:class:`ByteCache` keeps values (timed paths, export files) bounded in bytes, least recently used
first, and builds each value once even when several threads ask for it at the same time.

Core-free: plain values and a lock.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

from app.parsed import nbytes

__all__ = ["HISTORY_LENGTH", "ORIGINS", "ByteCache", "ResultStore", "result_bytes"]

HISTORY_LENGTH = 20  # results listed per recording (its history), and the scene's kept per recording
ORIGINS = ("api", "scene")  # who asked for an optimization: an HTTP caller, or the 3D scene itself
RESULT_KEEP_S = 600.0  # a caller's result stays downloadable at least this long [s]
RESULT_BYTES = 384 * 2**20  # callers' results kept in memory, at most
SCENE_RESULT_BYTES = 96 * 2**20  # the scene's own results kept in memory, at most


def result_bytes(stored) -> int:
    """The memory one stored result holds of its own [bytes]: its splines and per-sample arrays, not the
    demonstration (which the parsed-recordings cache shares between every result of a recording)."""
    result = stored.result
    return nbytes(result.position) + nbytes(result.orientation) + 1024


@dataclass
class _Entry:
    stored: Any
    origin: str
    made: float  # time.monotonic() when it was stored
    size: int


class ResultStore:
    """Optimization results by id (see the module docstring).

    Args:
        keep_s: a caller's result is kept at least this long [s].
        max_bytes: callers' results kept, at most [bytes] (oldest first beyond that).
        scene_bytes: the scene's own results kept, at most [bytes].
        per_recording: results listed per recording, and the scene's kept per recording.
        clock: the monotonic clock (tests pass their own).
    """

    def __init__(
        self,
        keep_s: float = RESULT_KEEP_S,
        max_bytes: int = RESULT_BYTES,
        scene_bytes: int = SCENE_RESULT_BYTES,
        per_recording: int = HISTORY_LENGTH,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.keep_s = keep_s
        self.max_bytes = max_bytes
        self.scene_bytes = scene_bytes
        self.per_recording = per_recording
        self._clock = clock
        self._lock = threading.Lock()
        self._by_id: dict[str, _Entry] = {}
        self._finished: dict[str, list[str]] = {}  # recording -> result ids, in the order they finished
        self._callers: OrderedDict[str, _Entry] = OrderedDict()  # oldest first
        self._scene: dict[str, deque[str]] = {}
        self._bytes = {"api": 0, "scene": 0}

    def add(self, stored, origin: str = "api") -> None:
        """Keep a new result (it becomes its recording's latest)."""
        if origin not in ORIGINS:
            raise ValueError(f"origin must be one of {', '.join(ORIGINS)}, got {origin!r}")
        entry = _Entry(stored, origin, self._clock(), result_bytes(stored))
        recording, result_id = stored.recording_id, stored.result_id
        with self._lock:
            self._by_id[result_id] = entry
            self._finished.setdefault(recording, []).append(result_id)
            self._bytes[origin] += entry.size
            if origin == "api":
                self._callers[result_id] = entry
                self._expire_callers()
                while self._bytes["api"] > self.max_bytes and len(self._callers) > 1:
                    self._forget(next(iter(self._callers)))
            else:
                kept = self._scene.setdefault(recording, deque())
                kept.append(result_id)
                while len(kept) > self.per_recording:
                    self._forget(kept[0])
                while self._bytes["scene"] > self.scene_bytes and self._oldest_scene() is not None:
                    self._forget(self._oldest_scene())

    def _oldest_scene(self) -> str | None:
        """The oldest scene result, None when only the newest one is left (it always stays)."""
        if sum(len(kept) for kept in self._scene.values()) <= 1:
            return None
        return min((kept[0] for kept in self._scene.values() if kept), key=lambda i: self._by_id[i].made)

    def _expire_callers(self) -> None:
        """Drop callers' results past keep_s that are no longer among their recording's latest results."""
        now = self._clock()
        for result_id, entry in list(self._callers.items()):
            if now - entry.made < self.keep_s:
                break  # the rest are younger
            recent = self._finished.get(entry.stored.recording_id, [])[-self.per_recording :]
            if result_id not in recent:
                self._forget(result_id)

    def _forget(self, result_id: str) -> None:
        entry = self._by_id.pop(result_id, None)
        if entry is None:
            return
        self._bytes[entry.origin] -= entry.size
        recording = entry.stored.recording_id
        finished = self._finished.get(recording)
        if finished is not None:
            finished.remove(result_id)
            if not finished:
                del self._finished[recording]
        if entry.origin == "api":
            self._callers.pop(result_id, None)
        else:
            kept = self._scene.get(recording)
            if kept is not None:
                kept.remove(result_id)
                if not kept:
                    del self._scene[recording]

    def get(self, recording_id: str, result_id: str):
        """The result with this id of this recording, or None when it is not (or no longer) kept."""
        with self._lock:
            entry = self._by_id.get(result_id)
        if entry is None or entry.stored.recording_id != recording_id:
            return None
        return entry.stored

    def contains(self, stored) -> bool:
        """Whether this very result is still kept (not deleted with its recording, not evicted)."""
        with self._lock:
            entry = self._by_id.get(stored.result_id)
        return entry is not None and entry.stored is stored

    def latest(self, recording_id: str):
        """The result of the recording that finished last, or None."""
        with self._lock:
            finished = self._finished.get(recording_id)
            return self._by_id[finished[-1]].stored if finished else None

    def history(self, recording_id: str) -> list:
        """The recording's latest HISTORY_LENGTH results (both pools), oldest first."""
        with self._lock:
            ids = self._finished.get(recording_id, [])[-self.per_recording :]
            return [self._by_id[i].stored for i in ids]

    def drop(self, recording_id: str) -> None:
        """Forget every result of a recording (it was deleted)."""
        with self._lock:
            for result_id in list(self._finished.get(recording_id, ())):
                self._forget(result_id)

    @property
    def size_bytes(self) -> dict[str, int]:
        """Bytes held by each pool."""
        with self._lock:
            return dict(self._bytes)


class ByteCache:
    """Values by key, bounded in bytes (least recently used first), each built once.

    Args:
        max_bytes: the most bytes kept; a value larger than ``max_item_bytes`` is returned but not kept.
        size: the bytes of a value.
    """

    def __init__(self, max_bytes: int, size: Callable[[Any], int], max_item_bytes: int | None = None) -> None:
        self.max_bytes = max_bytes
        self.max_item_bytes = max_bytes if max_item_bytes is None else max_item_bytes
        self._size = size
        self._lock = threading.Lock()
        self._entries: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self._bytes = 0
        self._building: dict[Hashable, threading.Lock] = {}
        self.builds = 0  # how many values were built (tests count them)

    @property
    def size_bytes(self) -> int:
        with self._lock:
            return self._bytes

    def peek(self, key: Hashable) -> Any | None:
        """The value kept for key, or None."""
        with self._lock:
            hit = self._entries.get(key)
            if hit is None:
                return None
            self._entries.move_to_end(key)
            return hit[0]

    def get(self, key: Hashable, build: Callable[[], Any], keep: Callable[[], bool] = lambda: True) -> Any:
        """The value of key: kept, or ``build()`` (once: a second caller of the same key waits for the first).

        Args:
            keep: asked after the build; False returns the value without keeping it (its source was deleted).
        """
        hit = self.peek(key)
        if hit is not None:
            return hit
        with self._lock:
            gate = self._building.setdefault(key, threading.Lock())
        with gate:
            hit = self.peek(key)
            if hit is not None:
                return hit
            try:
                value = build()
                self.put(key, value, keep)
            finally:
                with self._lock:
                    self._building.pop(key, None)
        return value

    def put(self, key: Hashable, value: Any, keep: Callable[[], bool] = lambda: True) -> None:
        """Keep a value (unless it is too large, or ``keep()`` says its source is gone)."""
        size = int(self._size(value))
        with self._lock:
            self.builds += 1
            if size > self.max_item_bytes or not keep():
                return
            old = self._entries.pop(key, None)
            if old is not None:
                self._bytes -= old[1]
            self._entries[key] = (value, size)
            self._bytes += size
            while self._bytes > self.max_bytes and self._entries:
                _, (_, dropped) = self._entries.popitem(last=False)
                self._bytes -= dropped

    def forget(self, match: Callable[[Hashable], bool]) -> None:
        """Drop every value whose key matches (e.g. of a deleted recording)."""
        with self._lock:
            for key in [k for k in self._entries if match(k)]:
                self._bytes -= self._entries.pop(key)[1]
