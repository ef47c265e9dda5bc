"""Recordings on disk: demonstrations (and their sEMG) kept in one folder, written atomically.

Each recording is ``<id>.csv`` (the demonstration), optionally ``<id>_semg.csv`` (its raw sEMG) and
``<id>.meta.json`` (name and creation time). Files are written to a temporary name and renamed in
one step, the metadata last, so a crash mid-save leaves every earlier recording intact and never a
half-written file under a listed name. Ids are checked against a strict pattern, so no id can
reach outside the folder.
"""

from __future__ import annotations

import json
import re
import secrets
import threading
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from app.errors import TeachingError
from app.demonstration import Demonstration
from app.io import atomic_write_text, parse_demonstration_csv, remove_stale_parts

__all__ = ["NotFoundError", "Recording", "RecordingStore"]

_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,79}$")
_AUXILIARY = ("_semg", "_semg_truth", "_truth")


class NotFoundError(TeachingError, KeyError):
    """No recording has this id."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "not found"


@dataclass(frozen=True)
class Recording:
    """One stored recording (the entry of GET /api/recordings)."""

    id: str
    name: str
    n_samples: int
    duration_s: float
    created: str
    has_semg: bool
    has_orientation: bool

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class RecordingStore:
    """The recordings folder.

    Args:
        root: the folder (created if missing).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        remove_stale_parts(self.root)  # leftovers of a save interrupted by a crash
        self._lock = threading.RLock()
        self._cache: dict[str, tuple[float, Demonstration]] = {}

    @staticmethod
    def check_id(recording_id: str) -> str:
        """Refuse ids that are not plain names (no path separators, no '..')."""
        if not isinstance(recording_id, str) or not _ID.match(recording_id):
            raise NotFoundError(f"no recording {str(recording_id)[:80]!r}: ids are 1-80 letters, digits, '-' or '_'")
        return recording_id

    def _path(self, recording_id: str, suffix: str = ".csv") -> Path:
        return self.root / f"{self.check_id(recording_id)}{suffix}"

    def ids(self) -> list[str]:
        """Ids of the stored demonstrations, sorted."""
        out = []
        for path in self.root.glob("*.csv"):
            stem = path.stem
            if stem.startswith(".") or any(stem.endswith(s) for s in _AUXILIARY) or not _ID.match(stem):
                continue
            out.append(stem)
        return sorted(out)

    def demonstration(self, recording_id: str) -> Demonstration:
        """The demonstration of a recording (parsed once per file version)."""
        path = self._path(recording_id)
        if not path.is_file():
            raise NotFoundError(f"no recording {recording_id!r}")
        mtime = path.stat().st_mtime_ns
        with self._lock:
            cached = self._cache.get(recording_id)
            if cached and cached[0] == mtime:
                return cached[1]
        demo = parse_demonstration_csv(path.read_text(encoding="utf-8"))
        with self._lock:
            self._cache[recording_id] = (mtime, demo)
        return demo

    def semg_text(self, recording_id: str) -> str | None:
        """The raw sEMG CSV stored with a recording, if any."""
        path = self._path(recording_id, "_semg.csv")
        return path.read_text(encoding="utf-8") if path.is_file() else None

    def entry(self, recording_id: str) -> Recording:
        demo = self.demonstration(recording_id)
        meta_path = self._path(recording_id, ".meta.json")
        meta = {}
        if meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError):
                meta = {}
        created = (
            meta.get("created") or datetime.fromtimestamp(self._path(recording_id).stat().st_mtime, UTC).isoformat()
        )
        return Recording(
            id=recording_id,
            name=str(meta.get("name", recording_id)),
            n_samples=demo.n_samples,
            duration_s=demo.duration,
            created=created,
            has_semg=self._path(recording_id, "_semg.csv").is_file(),
            has_orientation=demo.quaternion is not None,
        )

    def list(self) -> list[Recording]:
        out = []
        for recording_id in self.ids():
            try:
                out.append(self.entry(recording_id))
            except TeachingError:
                continue  # an unreadable file is not listed (it stays on disk for the user)
        return out

    def add(self, demonstration_csv: str, name: str | None = None, semg_csv: str | None = None) -> Recording:
        """Store a new recording; the text must already have been validated by the caller."""
        label = (name or "recording").strip()[:60] or "recording"
        slug = re.sub(r"[^A-Za-z0-9_-]+", "-", label).strip("-_")[:40] or "recording"
        with self._lock:
            recording_id = f"{slug}-{secrets.token_hex(3)}"
            while self._path(recording_id).exists():
                recording_id = f"{slug}-{secrets.token_hex(3)}"
            if semg_csv is not None:
                atomic_write_text(self._path(recording_id, "_semg.csv"), semg_csv)
            atomic_write_text(self._path(recording_id), demonstration_csv)
            meta = {"name": label, "created": datetime.now(UTC).isoformat(timespec="seconds")}
            atomic_write_text(self._path(recording_id, ".meta.json"), json.dumps(meta) + "\n")
        return self.entry(recording_id)

    def delete(self, recording_id: str) -> None:
        path = self._path(recording_id)
        if not path.is_file():
            raise NotFoundError(f"no recording {recording_id!r}")
        with self._lock:
            for suffix in (".meta.json", "_semg.csv", ".csv"):
                self._path(recording_id, suffix).unlink(missing_ok=True)
            self._cache.pop(recording_id, None)
