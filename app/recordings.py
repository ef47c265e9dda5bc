"""Recordings on disk: the user's demonstrations (and their sEMG) in one folder, plus read-only samples.

Each recording is ``<id>.csv`` (the demonstration), optionally ``<id>_semg.csv`` (its raw sEMG) and
``<id>.meta.json`` (name, creation time, and the figures the listing shows, written at save time so
that listing never parses a demonstration). Files are written to a temporary name and renamed in
one step, the demonstration last (a recording is listed once its demonstration exists), so a kill
at any point leaves either no recording or the whole one with its name, every earlier recording
intact, and never a half-written file under a listed name; a delete removes the demonstration
first. What an interrupted save left (a metadata or sEMG file without its demonstration) is removed
when the folder is next opened. Ids are checked against a strict pattern, so no id can
reach outside the folder. Demonstrations and sEMG are biometric data: they are written readable by
their owner only unless the store is told otherwise.

Bundled samples live in a second, read-only folder: they are listed and read like recordings but
cannot be overwritten or deleted.
"""

from __future__ import annotations

import errno
import json
import logging
import re
import secrets
import threading
import time
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

from app.demonstration import Demonstration
from app.errors import StorageError, TeachingError
from app.io import PRIVATE, atomic_write_text, parse_demonstration_csv, parse_semg_csv, remove_stale_parts
from app.parsed import ParsedCache, file_version
from app.semg import SemgRecording

__all__ = ["NotFoundError", "ReadOnlyError", "Recording", "RecordingStore"]

log = logging.getLogger(__name__)

_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,79}$")
_AUXILIARY = ("_semg", "_semg_truth", "_truth")
_SUFFIXES = (".csv", ".meta.json", "_semg.csv")  # every file of one recording; the demonstration first
_ORPHAN_AGE_S = 60.0  # a metadata or sEMG file without its demonstration, this old, is a save a kill interrupted


class NotFoundError(TeachingError, KeyError):
    """No recording has this id."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "not found"


class ReadOnlyError(TeachingError, PermissionError):
    """The recording is a bundled sample, which the studio never changes."""


@dataclass(frozen=True)
class Recording:
    """One stored recording (the entry of GET /api/recordings).

    Attributes:
        id: the recording's id (its file name without suffix).
        name: the name the user gave.
        n_samples: n + 1.
        duration_s: t_n - t_0 [s].
        created: ISO 8601 time of the save.
        has_semg: an sEMG file was stored with it.
        has_orientation: the demonstration has qw..qz.
        sample: a bundled, read-only sample.
        stiffness_source: where its stiffness comes from: "semg" (its sEMG file), "stiffness" or
            "tolerance" (its columns), or "uniform" (none: the optimization's uniform stiffness).
    """

    id: str
    name: str
    n_samples: int
    duration_s: float
    created: str
    has_semg: bool
    has_orientation: bool
    sample: bool = False
    stiffness_source: str = "stiffness"

    def to_dict(self) -> dict:
        return asdict(self)


def _storage_error(error: OSError, what: str) -> StorageError:
    full = error.errno in (errno.ENOSPC, errno.EDQUOT)
    reason = "the disk is full" if full else (error.strerror or str(error))
    return StorageError(f"cannot {what}: {reason} ({error.filename or ''})", full=full)


def _remove_orphans(folder: Path) -> int:
    """Delete the metadata and sEMG files of saves a kill interrupted before their demonstration was written
    (none is listed: a recording is its demonstration file); returns how many."""
    removed = 0
    now = time.time()
    for suffix in (".meta.json", "_semg.csv"):
        for path in folder.glob(f"*{suffix}"):
            recording_id = path.name[: -len(suffix)]
            if not _ID.match(recording_id) or (folder / f"{recording_id}.csv").exists():
                continue
            try:
                if now - path.stat().st_mtime > _ORPHAN_AGE_S:
                    path.unlink()
                    removed += 1
            except OSError:
                continue
    return removed


def _mtime(path: Path, recording_id: str) -> int:
    try:
        return path.stat().st_mtime_ns
    except FileNotFoundError:  # deleted since it was listed
        raise NotFoundError(f"no recording {recording_id!r}") from None


class RecordingStore:
    """The recordings folder, and optionally a read-only folder of bundled samples.

    Args:
        root: the user's folder (created if missing; a read-only folder still opens).
        samples: a folder of bundled samples, listed but never written, or None.
        private: write demonstrations and sEMG readable by the owner only.
    """

    def __init__(self, root: str | Path, samples: str | Path | None = None, private: bool = True) -> None:
        self.root = Path(root)
        self.samples = Path(samples) if samples is not None else None
        self.mode = PRIVATE if private else None
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            remove_stale_parts(self.root)  # leftovers of a save interrupted by a crash
            _remove_orphans(self.root)
        except OSError as error:
            log.warning("recordings folder %s is not writable (%s); saving will fail", self.root, error.strerror)
        self._lock = threading.RLock()
        self.parsed = ParsedCache()  # demonstrations and sEMG, parsed once per file version
        self._entries: dict[str, tuple[float, Recording]] = {}

    @staticmethod
    def check_id(recording_id: str) -> str:
        """Refuse ids that are not plain names (no path separators, no '..')."""
        if not isinstance(recording_id, str) or not _ID.match(recording_id):
            raise NotFoundError(f"no recording {str(recording_id)[:80]!r}: ids are 1-80 letters, digits, '-' or '_'")
        return recording_id

    def _folder(self, recording_id: str) -> Path:
        """Where a listed recording lives (the user's folder first); NotFoundError if it is not listed."""
        self.check_id(recording_id)
        for folder in (self.root, self.samples):
            if folder is not None and recording_id in self._ids_in(folder):
                return folder
        raise NotFoundError(f"no recording {recording_id!r}")

    def _path(self, recording_id: str, suffix: str = ".csv", folder: Path | None = None) -> Path:
        return (folder or self.root) / f"{self.check_id(recording_id)}{suffix}"

    @staticmethod
    def _ids_in(folder: Path) -> set[str]:
        out = set()
        try:
            paths = list(folder.glob("*.csv"))
        except OSError:
            return out
        for path in paths:
            stem = path.stem
            if stem.startswith(".") or any(stem.endswith(s) for s in _AUXILIARY) or not _ID.match(stem):
                continue
            out.add(stem)
        return out

    def ids(self) -> list[str]:
        """Ids of the stored demonstrations (user's and samples), sorted."""
        ids = self._ids_in(self.root)
        if self.samples is not None:
            ids |= self._ids_in(self.samples)
        return sorted(ids)

    def is_sample(self, recording_id: str) -> bool:
        """Whether the recording is a read-only bundled sample (NotFoundError if it is not listed)."""
        return self._folder(recording_id) == self.samples

    def demonstration(self, recording_id: str) -> Demonstration:
        """The demonstration of a recording (parsed once per file version, kept in ``self.parsed``)."""
        path = self._path(recording_id, folder=self._folder(recording_id))
        version = file_version(path)
        if version is None:  # deleted since it was listed
            raise NotFoundError(f"no recording {recording_id!r}")

        def parse() -> Demonstration:
            try:
                text = path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                raise TeachingError(f"recording {recording_id!r} is not UTF-8 text; the file is damaged") from None
            except FileNotFoundError:
                raise NotFoundError(f"no recording {recording_id!r}") from None
            return parse_demonstration_csv(text)

        return self.parsed.get(("demonstration", recording_id), version, parse)

    def demonstration_version(self, recording_id: str) -> tuple | None:
        """The version of a recording's demonstration file (None once deleted)."""
        return file_version(self._path(recording_id, folder=self._folder(recording_id)))

    def semg_version(self, recording_id: str) -> tuple | None:
        """The version of a recording's sEMG file (None without one): what was derived from it is kept per version."""
        return file_version(self._path(recording_id, "_semg.csv", self._folder(recording_id)))

    def has_semg(self, recording_id: str) -> bool:
        """Whether a recording has an sEMG file (nothing is read)."""
        return self.semg_version(recording_id) is not None

    def semg(self, recording_id: str) -> SemgRecording | None:
        """The parsed sEMG stored with a recording, if any (parsed once per file version)."""
        path = self._path(recording_id, "_semg.csv", self._folder(recording_id))
        version = file_version(path)
        if version is None:
            return None

        def parse() -> SemgRecording:
            try:
                return parse_semg_csv(path.read_text(encoding="utf-8"))
            except UnicodeDecodeError:
                raise TeachingError(f"the sEMG of recording {recording_id!r} is not UTF-8 text") from None

        return self.parsed.get(("semg", recording_id), version, parse)

    def semg_text(self, recording_id: str) -> str | None:
        """The raw sEMG CSV stored with a recording, if any."""
        path = self._path(recording_id, "_semg.csv", self._folder(recording_id))
        return path.read_text(encoding="utf-8") if path.is_file() else None

    def entry(self, recording_id: str) -> Recording:
        """The listing entry, from the metadata written at save time (parsing only when it lacks figures)."""
        folder = self._folder(recording_id)
        mtime = _mtime(self._path(recording_id, folder=folder), recording_id)
        with self._lock:
            cached = self._entries.get(recording_id)
            if cached and cached[0] == mtime:
                return cached[1]
        meta = self._meta(recording_id, folder)
        if not all(k in meta for k in ("n_samples", "duration_s", "has_orientation", "stiffness_source")):
            demo = self.demonstration(recording_id)
            meta |= {
                "n_samples": demo.n_samples,
                "duration_s": demo.duration,
                "has_orientation": demo.quaternion is not None,
                "stiffness_source": demo.stiffness_source,
            }
        has_semg = self._path(recording_id, "_semg.csv", folder).is_file()
        created = meta.get("created") or datetime.fromtimestamp(mtime / 1e9, UTC).isoformat(timespec="seconds")
        entry = Recording(
            id=recording_id,
            name=str(meta.get("name", recording_id))[:200],
            n_samples=int(meta["n_samples"]),
            duration_s=float(meta["duration_s"]),
            created=str(created),
            has_semg=has_semg,
            has_orientation=bool(meta["has_orientation"]),
            sample=folder == self.samples,
            stiffness_source="semg" if has_semg else str(meta["stiffness_source"]),
        )
        with self._lock:
            self._entries[recording_id] = (mtime, entry)
        return entry

    def _meta(self, recording_id: str, folder: Path) -> dict:
        meta_path = self._path(recording_id, ".meta.json", folder)
        if not meta_path.is_file():
            return {}
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            log.warning("ignoring the unreadable metadata of recording %r: %s", recording_id, error)
            return {}
        if not isinstance(meta, dict):
            log.warning("ignoring the metadata of recording %r: not a JSON object", recording_id)
            return {}
        return meta

    def metadata(self, recording_id: str) -> dict:
        """The recording's metadata object (name, created, and what other parts stored there)."""
        return self._meta(recording_id, self._folder(recording_id))

    def list(self) -> list[Recording]:
        """Every readable recording; an unreadable one is skipped with a warning in the log."""
        out = []
        for recording_id in self.ids():
            try:
                out.append(self.entry(recording_id))
            except (TeachingError, OSError, ValueError, KeyError, TypeError) as error:
                log.warning("not listing recording %r: %s", recording_id, error)
        return out

    def add(
        self,
        demonstration_csv: str,
        name: str | None = None,
        semg_csv: str | None = None,
        demonstration: Demonstration | None = None,
    ) -> Recording:
        """Store a new recording (demonstration: the text already parsed, to skip parsing it again)."""
        demo = demonstration if demonstration is not None else parse_demonstration_csv(demonstration_csv)
        label = (name or "recording").strip()[:60] or "recording"
        slug = re.sub(r"[^A-Za-z0-9_-]+", "-", label).strip("-_")[:40] or "recording"
        with self._lock:
            recording_id = f"{slug}-{secrets.token_hex(3)}"
            while recording_id in self.ids():
                recording_id = f"{slug}-{secrets.token_hex(3)}"
            meta = {
                "name": label,
                "created": datetime.now(UTC).isoformat(timespec="seconds"),
                "n_samples": demo.n_samples,
                "duration_s": demo.duration,
                "has_orientation": demo.quaternion is not None,
                "stiffness_source": demo.stiffness_source,
            }
            try:  # the demonstration last: a recording is listed once its demonstration exists, whole
                if semg_csv is not None:
                    atomic_write_text(self._path(recording_id, "_semg.csv"), semg_csv, self.mode)
                atomic_write_text(self._path(recording_id, ".meta.json"), json.dumps(meta) + "\n", self.mode)
                atomic_write_text(self._path(recording_id), demonstration_csv, self.mode)
            except OSError as error:
                for suffix in _SUFFIXES:
                    self._path(recording_id, suffix).unlink(missing_ok=True)
                raise _storage_error(error, "save the recording") from error
        return self.entry(recording_id)

    def update_metadata(self, recording_id: str, **values) -> None:
        """Merge values into a user recording's metadata (atomically)."""
        if self.is_sample(recording_id):
            raise ReadOnlyError(f"recording {recording_id!r} is a bundled sample and cannot be changed")
        with self._lock:
            meta = self._meta(recording_id, self.root) | values
            try:
                atomic_write_text(self._path(recording_id, ".meta.json"), json.dumps(meta) + "\n", self.mode)
            except OSError as error:
                raise _storage_error(error, "save the recording's metadata") from error
            self._entries.pop(recording_id, None)

    def delete(self, recording_id: str) -> None:
        """Remove exactly this recording's files (demonstration, its sEMG, its metadata)."""
        if self.is_sample(recording_id):
            raise ReadOnlyError(f"recording {recording_id!r} is a bundled sample; samples cannot be deleted")
        with self._lock:
            try:
                for suffix in _SUFFIXES:  # the demonstration first: from then on it is not listed at all
                    self._path(recording_id, suffix).unlink(missing_ok=True)
            except OSError as error:
                raise _storage_error(error, "delete the recording") from error
            self._entries.pop(recording_id, None)
        self.parsed.forget(recording_id)
