"""The studio's current MVC calibration: which one is in use, its version, and its file in the recordings folder.

A new calibration (from an MVC recording, or the live guided capture) replaces the current one and
bumps the version (what was derived from sEMG is kept per version); it is saved atomically as
``calibration.json`` in the recordings folder and loaded from there at the next start.
"""

from __future__ import annotations

import functools
import json
import logging
import threading
from dataclasses import replace
from pathlib import Path

from app.errors import StorageError, TeachingError
from app.io import parse_semg_csv, write_json
from app.io.semg import check_calibration_length
from app.semg import Calibration, CalibrationResult, calibrate
from app.studio import parser

__all__ = ["CALIBRATION_FILE", "CalibrationState"]

log = logging.getLogger(__name__)

CALIBRATION_FILE = "calibration.json"  # the current calibration, in the user's recordings folder


class CalibrationState:
    """The current calibration (a fresh result with its warnings and envelope, or one loaded from disk).

    Args:
        root: the recordings folder (its CALIBRATION_FILE is the saved calibration).
        mode: the file mode calibrations are saved with.

    Its fields are read and written under its own lock; every method returns immutable values or copies.
    """

    def __init__(self, root: Path, mode: int) -> None:
        self.root, self.mode = Path(root), mode
        self._lock = threading.Lock()
        self._current: CalibrationResult | Calibration | None = None
        self._saved_body: dict | None = None  # the JSON of a calibration loaded from disk
        self._version = 0  # bumped by each new calibration (sEMG stiffness is kept per version)

    @property
    def calibration(self) -> Calibration | None:
        """The current MVC calibration, or None."""
        return self.snapshot()[0]

    @property
    def version(self) -> int:
        """Increments with every new calibration."""
        with self._lock:
            return self._version

    def snapshot(self) -> tuple[Calibration | None, int]:
        """The current calibration and its version, read together."""
        with self._lock:
            current, version = self._current, self._version
        return (current.calibration if isinstance(current, CalibrationResult) else current), version

    def body(self) -> dict | None:
        """The calibration JSON with its warnings and envelope (for the page's plot), or None."""
        with self._lock:
            current, saved = self._current, self._saved_body
        if current is None:
            return None
        if isinstance(current, CalibrationResult):
            body = current.calibration.to_dict()
            body["warnings"] = list(current.warnings)
            step = max(1, len(current.t) // 2000)
            body["envelope"] = {"t": current.t[::step].tolist(), "sum": current.envelope_sum[::step].tolist()}
            return body
        return saved

    def load(self) -> None:
        """Make the saved calibration the current one (a missing or unreadable file is ignored, logged)."""
        path = self.root / CALIBRATION_FILE
        if not path.is_file():
            return
        try:
            body = json.loads(path.read_text(encoding="utf-8"))
            calibration = Calibration.from_dict(body, str(path))
        except (OSError, ValueError, TeachingError) as error:
            log.warning("ignoring the saved calibration %s: %s", path, error)
            return
        with self._lock:
            self._saved_body = body
            self._current = calibration
            self._version += 1

    @staticmethod
    def from_semg(text: str, rate_hz: float | None, mains_hz: float) -> CalibrationResult:
        """The calibration of an MVC recording (parsed like an upload: in a child process when large).

        Args:
            text: the sEMG CSV.
            rate_hz: its rate if it has no t column.
            mains_hz: 50 or 60.
        """
        recording = parser.parse_in_child(functools.partial(parse_semg_csv, rate_hz=rate_hz), text)
        check_calibration_length(recording)
        result = calibrate(recording.signal, recording.rate_hz, mains_hz)
        if rate_hz is not None and recording.timed:
            note = (
                f"the rate {rate_hz:g} Hz has no effect: the file has a t column, whose times give its rate "
                f"({recording.rate_hz:g} Hz); a rate applies to a file without a t column"
            )
            result = replace(result, warnings=[*result.warnings, note])
        return result

    def set(self, result: CalibrationResult) -> None:
        """Make a calibration the current one."""
        with self._lock:
            self._current = result
            self._saved_body = None
            self._version += 1

    def save(self) -> None:
        """Save the current calibration atomically, as the one used after a restart.

        Raises:
            StorageError: it could not be written (it stays the current one).
        """
        try:
            write_json(self.root / CALIBRATION_FILE, self.body(), self.mode)
        except OSError as error:
            raise StorageError(f"the calibration is in use but could not be saved: {error.strerror}") from error
