"""The studio's state, shared by the HTTP API, the 3D GUI and every browser tab.

Every face of the app calls these methods, which call the numerical core: recordings, the current
MVC calibration, optimizations (with the fits kept between runs, so the sliders are live) and
exports.

Who owns what (threads):
- ``Studio`` is called from FastAPI's worker threads and from the GUI's worker thread at once.
  Its own fields (the calibration, the results and their history, the export cache) are read and
  written only under ``self._lock``; methods return immutable values (frozen dataclasses, text).
- The optimizer (``TrajectoryOptimizer``) guards its fit caches with its own lock; at most
  ``max_running`` optimizations run at once (two cores), ``max_waiting`` more may wait, and any
  further caller gets :class:`BusyError` at once instead of waiting past its time budget.
- The recordings folder (``RecordingStore``) serializes its writes with its own lock.
- Listeners (``self.listeners``) are called after a change, outside the lock, on the thread that
  made the change; the GUI's listener only queues the event for its own loop.
"""

from __future__ import annotations

import json
import logging
import secrets
import threading
import time
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from app.errors import BudgetExceededError, BusyError, SignalError, StorageError, TeachingError
from app.io import parse_demonstration_csv, parse_semg_csv, trajectory_csv, write_json
from app.recordings import NotFoundError, Recording, RecordingStore
from app.selection import SharedSelection
from app.semg import Calibration, CalibrationResult, calibrate, semg_stiffness_for_demonstration
from app.splines import Demonstration, OptimizationConfig, OptimizationResult, TrajectoryOptimizer, sample_times

__all__ = ["CALIBRATION_FILE", "StoredResult", "Studio"]

log = logging.getLogger(__name__)

CALIBRATION_FILE = "calibration.json"  # the current calibration, in the user's recordings folder
HISTORY_LENGTH = 20  # optimizations kept per recording


@dataclass(frozen=True)
class StoredResult:
    """One optimization of one recording, with its identity.

    Attributes:
        result_id: unique id of this optimization (``GET ...?result=ID`` fetches its exports).
        recording_id: the recording it optimized.
        result: the optimized trajectory.
        created: ISO 8601 time it finished.
        seconds: how long it took, waiting included [s].
    """

    result_id: str
    recording_id: str
    result: OptimizationResult
    created: str
    seconds: float

    def report(self) -> dict:
        """The report JSON (docs/formats.md) with this result's identity."""
        return self.result.report() | {"result_id": self.result_id, "recording_id": self.recording_id}

    def summary(self) -> dict:
        """One row of the optimization history."""
        config, position = self.result.config, self.result.position
        return {
            "result_id": self.result_id,
            "created": self.created,
            "rho_min": config.rho_min,
            "rho_max": config.rho_max,
            "lambda": config.lam,
            "constraint": config.constraint.value,
            "n_control_points": position.spline.n_control_points,
            "max_violation_ratio": position.max_violation_ratio,
            "J2": position.J2,
            "seconds": self.seconds,
        }


class Studio:
    """State of one running studio.

    Args:
        store: the recordings folder.
        max_running: optimizations that may run at once.
        max_waiting: optimizations that may wait for a free slot; more are refused with BusyError.
    """

    def __init__(self, store: RecordingStore, max_running: int = 2, max_waiting: int = 4) -> None:
        self.store = store
        self.optimizer = TrajectoryOptimizer()
        self.listeners: list = []  # called with (event, recording id) after changes
        self.selection = SharedSelection()  # the recording and parameters the page and the 3D panel share
        self._lock = threading.RLock()
        self._calibration: CalibrationResult | Calibration | None = None
        self._saved_body: dict | None = None  # the JSON of a calibration loaded from disk
        self._history: dict[str, list[StoredResult]] = {}
        self._exports: dict[tuple, str] = {}
        self._generation: dict[str, int] = {}  # bumped on delete: late results of a deleted recording are dropped
        self._slots = threading.BoundedSemaphore(max_running)
        self._admitted = threading.BoundedSemaphore(max_running + max_waiting)
        self._load_calibration()

    @classmethod
    def open(cls, root: str | Path, samples: str | Path | None = None, private: bool = True) -> Studio:
        """The studio of a recordings folder (and a read-only folder of bundled samples)."""
        return cls(RecordingStore(root, samples, private))

    def _notify(self, event: str, recording_id: str | None = None) -> None:
        for listener in list(self.listeners):
            try:
                listener(event, recording_id)
            except Exception:  # a broken listener must not undo a change that already happened
                log.exception("studio listener failed on %s %s", event, recording_id)

    # The calibration -------------------------------------------------------------------------

    @property
    def calibration(self) -> Calibration | None:
        """The current MVC calibration, or None."""
        with self._lock:
            current = self._calibration
        return current.calibration if isinstance(current, CalibrationResult) else current

    @property
    def calibration_result(self) -> CalibrationResult | None:
        """The current calibration with its envelope (None if it was loaded from a bare JSON)."""
        with self._lock:
            current = self._calibration
        return current if isinstance(current, CalibrationResult) else None

    def calibration_body(self) -> dict | None:
        """The calibration JSON with its warnings and envelope (for the page's plot), or None."""
        with self._lock:
            current = self._calibration
        if current is None:
            return None
        if isinstance(current, CalibrationResult):
            body = current.calibration.to_dict()
            body["warnings"] = list(current.warnings)
            step = max(1, len(current.t) // 2000)
            body["envelope"] = {"t": current.t[::step].tolist(), "sum": current.envelope_sum[::step].tolist()}
            return body
        return self._saved_body

    def _load_calibration(self) -> None:
        path = self.store.root / CALIBRATION_FILE
        if not path.is_file():
            return
        try:
            body = json.loads(path.read_text(encoding="utf-8"))
            calibration = Calibration.from_dict(body)
        except (OSError, ValueError, TeachingError) as error:
            log.warning("ignoring the saved calibration %s: %s", path, error)
            return
        self._saved_body = body
        self._calibration = calibration

    def set_calibration_from_semg(
        self, text: str, rate_hz: float | None = None, mains_hz: float = 50.0, persist: bool = True
    ) -> CalibrationResult:
        """Calibrate from an MVC recording and make it the current calibration.

        Args:
            text: the sEMG CSV.
            rate_hz: its rate if it has no t column.
            mains_hz: 50 or 60.
            persist: save it (atomically) as the calibration used after a restart.
        """
        recording = parse_semg_csv(text, rate_hz)
        result = calibrate(recording.signal, recording.rate_hz, mains_hz)
        with self._lock:
            self._calibration = result
            self._saved_body = None
        if persist:
            body = self.calibration_body()
            try:
                write_json(self.store.root / CALIBRATION_FILE, body)
            except OSError as error:
                raise StorageError(f"the calibration is in use but could not be saved: {error.strerror}") from error
        self._notify("calibration")
        return result

    # Recordings ------------------------------------------------------------------------------

    def add_recording(
        self, demonstration_text: str, name: str | None = None, semg_text: str | None = None
    ) -> Recording:
        """Validate and store an uploaded demonstration (and its sEMG)."""
        demo = parse_demonstration_csv(demonstration_text)  # validates before anything is written
        if semg_text is not None:
            recording = parse_semg_csv(semg_text)
            calibration = self.calibration
            if calibration is not None:
                semg_stiffness_for_demonstration(demo, recording, calibration)  # validates alignment
        entry = self.store.add(demonstration_text, name, semg_text)
        self._notify("recording", entry.id)
        return entry

    def save_demonstration(self, demo: Demonstration, name: str) -> Recording:
        """Store a demonstration taught in the studio."""
        from app.io import demonstration_csv

        entry = self.store.add(demonstration_csv(demo), name)
        self._notify("recording", entry.id)
        return entry

    def delete_recording(self, recording_id: str) -> None:
        """Delete a recording and every result of it (a late optimization of it is dropped)."""
        self.store.delete(recording_id)
        with self._lock:
            self._generation[recording_id] = self._generation.get(recording_id, 0) + 1
            self._history.pop(recording_id, None)
            self._exports = {k: v for k, v in self._exports.items() if k[0] != recording_id}
        self._notify("deleted", recording_id)

    def demonstration(self, recording_id: str) -> Demonstration:
        """The demonstration, with stiffness from its sEMG when it has one and a calibration exists."""
        demo = self.store.demonstration(recording_id)
        semg = self.store.semg_text(recording_id)
        calibration = self.calibration
        if semg is not None and (demo.stiffness is None or calibration is not None):
            if calibration is None:
                raise SignalError(
                    f"recording {recording_id!r} takes its stiffness from sEMG: upload an MVC calibration first"
                )
            demo = semg_stiffness_for_demonstration(demo, parse_semg_csv(semg), calibration)
        return demo

    # Optimizations ---------------------------------------------------------------------------

    def optimize(self, recording_id: str, config: OptimizationConfig) -> StoredResult:
        """Optimize a recording on the bounded pool; the result becomes its latest.

        Raises:
            BusyError: max_running optimizations run and max_waiting wait already.
            BudgetExceededError: no slot freed, or the optimization did not finish, within the budget.
        """
        start = time.perf_counter()
        with self._lock:
            generation = self._generation.get(recording_id, 0)
        demo = self.demonstration(recording_id)
        if not self._admitted.acquire(blocking=False):
            raise BusyError("the studio is busy with other optimizations; try again in a moment", 2.0)
        try:
            if not self._slots.acquire(timeout=config.time_budget_s):
                raise BudgetExceededError(
                    f"no optimization slot became free within the time budget of {config.time_budget_s:g} s"
                )
            try:
                remaining = config.time_budget_s - (time.perf_counter() - start)
                budgeted = replace(config, time_budget_s=max(remaining, 1e-3))
                result = self.optimizer.optimize(demo, budgeted)
            finally:
                self._slots.release()
        finally:
            self._admitted.release()
        stored = StoredResult(
            result_id=secrets.token_hex(6),
            recording_id=recording_id,
            result=result,
            created=datetime.now(UTC).isoformat(timespec="milliseconds"),
            seconds=time.perf_counter() - start,
        )
        with self._lock:
            if self._generation.get(recording_id, 0) != generation:
                raise NotFoundError(f"recording {recording_id!r} was deleted while it was being optimized")
            history = self._history.setdefault(recording_id, [])
            history.append(stored)
            del history[:-HISTORY_LENGTH]
        self._notify("optimized", recording_id)
        return stored

    def history(self, recording_id: str) -> list[StoredResult]:
        """The optimizations of a recording kept in memory, oldest first."""
        self.store.check_id(recording_id)
        with self._lock:
            return list(self._history.get(recording_id, ()))

    def result(self, recording_id: str, result_id: str | None = None) -> StoredResult:
        """One optimization of a recording: the given id, or the latest (the last to finish)."""
        history = self.history(recording_id)
        if result_id is not None:
            for stored in history:
                if stored.result_id == result_id:
                    return stored
            self.store.entry(recording_id)  # 404 for the recording first
            raise NotFoundError(f"recording {recording_id!r} has no optimization {str(result_id)[:40]!r}")
        if not history:
            self.store.entry(recording_id)  # 404 if the recording does not exist
            raise NotFoundError(f"recording {recording_id!r} has not been optimized yet: POST .../optimize first")
        return history[-1]

    def latest(self, recording_id: str) -> OptimizationResult:
        """The latest optimization's trajectory."""
        return self.result(recording_id).result

    def trajectory_csv(
        self, recording_id: str, rate_hz: float | None = None, joints: bool = True, result_id: str | None = None
    ) -> str:
        """The trajectory CSV of an optimization (default the latest), at the demonstration's times or a rate."""
        stored = self.result(recording_id, result_id)
        key = (recording_id, stored.result_id, rate_hz, joints)
        with self._lock:
            cached = self._exports.get(key)
        if cached is not None:
            return cached
        demo = stored.result.demonstration
        times = sample_times(demo.t[0], demo.duration, rate_hz) if rate_hz is not None else None
        columns = stored.result.sample(times)
        if joints:
            columns |= joint_columns(columns)
        text = trajectory_csv(columns)
        with self._lock:
            if len(self._exports) > 64:
                self._exports.clear()
            if stored in self._history.get(recording_id, ()):  # not deleted meanwhile
                self._exports[key] = text
        return text


_MODELS = threading.local()  # one Panda model per thread: exports never queue behind each other


def joint_columns(columns: dict) -> dict:
    """q1..q7 of the simulated Panda following trajectory columns (inverse kinematics)."""
    from app.robot import PandaModel, trajectory_ik
    from app.splines.orientation import rotation_matrices

    model = getattr(_MODELS, "model", None)
    if model is None:
        model = _MODELS.model = PandaModel()
    positions = np.c_[columns["x"], columns["y"], columns["z"]]
    rotations = None
    if "qw" in columns:
        rotations = rotation_matrices(np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]])
    q = trajectory_ik(model, positions, rotations)
    return {f"q{k + 1}": q[:, k] for k in range(7)}
