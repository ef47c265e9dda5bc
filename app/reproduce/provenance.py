"""Which code and data a report was made from, and whether they have changed since.

``provenance(recordings)`` records the commit (``git rev-parse HEAD``), whether the tree was
dirty, and a SHA-256 digest of every file the run depended on: the app/ modules it imported
(read from ``sys.modules`` after the run, leaving out the command-line and GUI faces other than
``app/cli/reproduce.py``) and the recordings it read. ``changed_files(provenance, root)`` is the
cheap staleness check: it recomputes the digests without running anything.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

__all__ = ["REPO_ROOT", "changed_files", "dependency_files", "digest", "git_changes", "provenance"]

REPO_ROOT = Path(__file__).resolve().parents[2]
# Faces that a run may have imported but that do not shape its numbers.
_FACES = ("app.cli", "app.gui", "app.api", "app.server", "app.studio")


def digest(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=REPO_ROOT, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def dependency_files(recordings_read: list[Path]) -> list[Path]:
    """The app/ modules imported so far (but the faces) and the recordings read, as absolute paths."""
    app_dir = REPO_ROOT / "app"
    files = {REPO_ROOT / "app" / "cli" / "reproduce.py"}
    for name, module in list(sys.modules.items()):
        if not (name == "app" or name.startswith("app.")) or name.startswith(_FACES):
            continue
        origin = getattr(module, "__file__", None)
        if origin and Path(origin).resolve().is_relative_to(app_dir):
            files.add(Path(origin).resolve())
    files.update(Path(p).resolve() for p in recordings_read)
    return sorted(files)


def provenance(recordings_read: list[Path]) -> dict:
    """The commit, the dirty flag and the digests of every file the run depended on.

    Returns:
        {"commit": sha or None, "dirty": bool or None, "files": {path relative to the repository: sha256}}.
    """
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    files = {}
    for path in dependency_files(recordings_read):
        key = path.relative_to(REPO_ROOT).as_posix() if path.is_relative_to(REPO_ROOT) else path.as_posix()
        files[key] = digest(path)
    return {
        "commit": commit.strip() if commit else None,
        "dirty": bool(status.strip()) if status is not None else None,
        "files": files,
    }


def changed_files(record: dict, root: Path = REPO_ROOT) -> list[str]:
    """The recorded files whose content differs now (or that are gone), by their recorded names."""
    changed = []
    for name, recorded in sorted(record["files"].items()):
        path = root / name
        if not path.is_file() or digest(path) != recorded:
            changed.append(name)
    return changed


def git_changes(record: dict, names: list[str]) -> str:
    """``git diff --stat`` of the named files since the recorded commit, or "" without git."""
    if not record.get("commit") or not names:
        return ""
    return (_git("diff", "--stat", record["commit"], "--", *names) or "").strip()
