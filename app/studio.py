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
import multiprocessing
import secrets
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

from app.errors import BudgetExceededError, BusyError, SignalError, StorageError, TeachingError
from app.io import parse_demonstration_csv, parse_semg_csv, trajectory_csv, write_json
from app.lsl import LiveLink
from app.recordings import NotFoundError, Recording, RecordingStore
from app.robot import ExportConfig, Placement, RobotTrajectory, robot_trajectory
from app.selection import SharedSelection
from app.semg import Calibration, CalibrationResult, calibrate, semg_stiffness_for_demonstration
from app.splines import Demonstration, OptimizationConfig, OptimizationResult, TrajectoryOptimizer

__all__ = ["CALIBRATION_FILE", "StoredResult", "Studio"]

log = logging.getLogger(__name__)

CALIBRATION_FILE = "calibration.json"  # the current calibration, in the user's recordings folder
HISTORY_LENGTH = 20  # optimizations kept per recording
EXPORTS_KEPT = 16  # robot trajectories (and their CSV / MCAP files) kept in memory


@dataclass(frozen=True)
class StoredResult:
    """One optimization of one recording, with its identity.

    Attributes:
        result_id: unique id of this optimization (``GET ...?result=ID`` fetches its exports).
        recording_id: the recording it optimized.
        result: the optimized trajectory.
        created: ISO 8601 time it finished.
        seconds: how long it took, waiting included [s].
        export: the time law and speed asked with it (its exports use them; the placement is the
            recording's current one).
    """

    result_id: str
    recording_id: str
    result: OptimizationResult
    created: str
    seconds: float
    export: ExportConfig = ExportConfig()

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
            "compute_seconds": self.result.compute_seconds,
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
        self._calibration_version = 0  # bumped by each new calibration (sEMG stiffness is kept per version)
        self._history: dict[str, list[StoredResult]] = {}
        self._exports: dict[tuple, object] = {}  # (recording, result, export, kind) -> trajectory, CSV or MCAP
        self._placements: dict[str, Placement] = {}  # placements of read-only samples (not saved)
        self._generation: dict[str, int] = {}  # bumped on delete: late results of a deleted recording are dropped
        self._slots = threading.BoundedSemaphore(max_running)
        self._admitted = threading.BoundedSemaphore(max_running + max_waiting)
        # the one live sEMG stream (LSL), which starts with the current calibration
        self.live = LiveLink(on_calibration=self.set_calibration_result, current_calibration=lambda: self.calibration)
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
    def calibration_version(self) -> int:
        """Increments with every new calibration (what was derived from sEMG is kept per version)."""
        with self._lock:
            return self._calibration_version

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
            calibration = Calibration.from_dict(body, str(path))
        except (OSError, ValueError, TeachingError) as error:
            log.warning("ignoring the saved calibration %s: %s", path, error)
            return
        self._saved_body = body
        self._calibration = calibration
        self._calibration_version += 1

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
        if rate_hz is not None and recording.timed:
            note = (
                f"the rate {rate_hz:g} Hz has no effect: the file has a t column, whose times give its rate "
                f"({recording.rate_hz:g} Hz); a rate applies to a file without a t column"
            )
            result = replace(result, warnings=[*result.warnings, note])
        return self.set_calibration_result(result, persist)

    def set_calibration_result(self, result: CalibrationResult, persist: bool = True) -> CalibrationResult:
        """Make a calibration (from a file or the live guided capture) the current one, also for the live stream."""
        with self._lock:
            self._calibration = result
            self._saved_body = None
            self._calibration_version += 1
        self.live.set_calibration(result.calibration)
        if persist:
            body = self.calibration_body()
            try:
                write_json(self.store.root / CALIBRATION_FILE, body, self.store.mode)
            except OSError as error:
                raise StorageError(f"the calibration is in use but could not be saved: {error.strerror}") from error
        self._notify("calibration")
        return result

    # Recordings ------------------------------------------------------------------------------

    def add_recording(
        self, demonstration_text: str, name: str | None = None, semg_text: str | None = None
    ) -> Recording:
        """Validate and store an uploaded demonstration (and its sEMG)."""
        demo = _parse(parse_demonstration_csv, demonstration_text)  # validates before anything is written
        if semg_text is not None:
            recording = _parse(parse_semg_csv, semg_text)
            calibration = self.calibration
            if calibration is not None:
                semg_stiffness_for_demonstration(demo, recording, calibration)  # validates alignment
        entry = self.store.add(demonstration_text, name, semg_text, demo)
        self._notify("recording", entry.id)
        return entry

    def save_demonstration(self, demo: Demonstration, name: str) -> Recording:
        """Store a demonstration taught in the studio."""
        from app.io import demonstration_csv

        entry = self.store.add(demonstration_csv(demo), name, demonstration=demo)
        self._notify("recording", entry.id)
        return entry

    def save_live_take(self, demo: Demonstration, name: str) -> Recording:
        """Store a demonstration taught with the live stream connected, with the raw sEMG of the take.

        Args:
            demo: the take, ``t`` on the LSL clock (``self.live.clock()`` at its start plus k * 0.01 s).
            name: the recording's name.

        Both files are saved on that clock with its origin at the take's first sample (the sEMG starts
        a few seconds before, at negative t, so that the filters settle on replay); with a calibration,
        the demonstration's stiffness column is what was seen live (the causal envelope of the saved
        sEMG), which replay and ``optimize --semg --semg-alignment causal`` reproduce exactly; the
        default ``centred`` alignment of an optimization removes the live envelope's half-window lag.
        """
        from app.io import demonstration_csv, semg_csv

        segment = self.live.take_semg(float(demo.t[0]), float(demo.t[-1]))
        origin = float(demo.t[0])
        semg_text = semg_csv(segment.t - origin, segment.signal, exact=True)
        take = replace(demo, t=demo.t - origin)  # every column of the take, on its own clock
        calibration = self.calibration
        if calibration is not None:
            take = semg_stiffness_for_demonstration(take, parse_semg_csv(semg_text), calibration, "causal")
        entry = self.store.add(demonstration_csv(take), name, semg_text)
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

    def demonstration(self, recording_id: str, semg_alignment: str = "centred") -> Demonstration:
        """The demonstration, with stiffness from its sEMG when it has one and a calibration exists.

        Parsed, filtered and joined once per version of its files and of the calibration
        (``store.parsed``): the live sliders get the very same object each time, so the optimizer's
        fits are reused too.
        """
        demo_version = self.store.demonstration_version(recording_id)
        demo = self.store.demonstration(recording_id)
        semg_version = self.store.semg_version(recording_id)
        with self._lock:
            current, calibration_version = self._calibration, self._calibration_version
        calibration = current.calibration if isinstance(current, CalibrationResult) else current
        if semg_version is None or (demo.stiffness is not None and calibration is None):
            return demo
        if calibration is None:
            raise SignalError(
                f"recording {recording_id!r} takes its stiffness from sEMG: upload an MVC calibration first"
            )

        def join() -> Demonstration:
            recording = self.store.semg(recording_id)
            if recording is None:  # deleted meanwhile
                raise NotFoundError(f"recording {recording_id!r} has no sEMG file any more")
            return semg_stiffness_for_demonstration(demo, recording, calibration, semg_alignment)

        version = (demo_version, semg_version, calibration_version)
        return self.store.parsed.get(("stiffness", recording_id, semg_alignment), version, join)

    # Optimizations ---------------------------------------------------------------------------

    def optimize(
        self,
        recording_id: str,
        config: OptimizationConfig,
        export: ExportConfig | None = None,
        place: Placement | None = None,
    ) -> StoredResult:
        """Optimize a recording on the bounded pool; the result becomes its latest.

        Args:
            export: the time law and speed of this result's exports (default: the demonstration's timing).
            place: a new placement of the recording, saved with it before the optimization (None: unchanged).

        Raises:
            BusyError: max_running optimizations run and max_waiting wait already.
            BudgetExceededError: no slot freed, or the optimization did not finish, within the budget.
        """
        start = time.perf_counter()
        with self._lock:
            generation = self._generation.get(recording_id, 0)
        demo = self.demonstration(recording_id, config.semg_alignment)
        if place is not None:
            self.set_placement(recording_id, place)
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
                try:
                    result = self.optimizer.optimize(demo, budgeted)
                except BudgetExceededError as error:
                    waited = config.time_budget_s - remaining
                    if waited < 0.5:
                        raise
                    raise BudgetExceededError(
                        f"{error} (of the time budget of {config.time_budget_s:g} s, {waited:.1f} s went by "
                        "waiting for other optimizations to finish)"
                    ) from error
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
            export=export or ExportConfig(),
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

    # Placement and robot-ready exports ---------------------------------------------------------

    def placement(self, recording_id: str) -> Placement:
        """Where the recording is placed in the robot's frame (saved with it; identity by default)."""
        with self._lock:
            if recording_id in self._placements:
                return self._placements[recording_id]
        saved = self.store.metadata(recording_id).get("placement")
        return Placement.from_value(saved) if saved is not None else Placement()

    def set_placement(self, recording_id: str, placement: Placement) -> Placement:
        """Place a recording; saved in its metadata (kept in memory for a read-only sample)."""
        placement = Placement.from_value(placement)
        if self.store.is_sample(recording_id):
            self.store.entry(recording_id)
            with self._lock:
                self._placements[recording_id] = placement
        else:
            self.store.update_metadata(recording_id, placement=placement.to_dict())
        self._notify("placement", recording_id)
        return placement

    def _export_config(self, stored: StoredResult, export: ExportConfig | None, **overrides) -> ExportConfig:
        base = export or stored.export.with_placement(self.placement(stored.recording_id))
        values = {"rate_hz": base.rate_hz, "joints": base.joints} | overrides
        return ExportConfig(base.time_law, base.speed, base.placement, values["rate_hz"], values["joints"])

    def _cached(self, stored: StoredResult, key: tuple, build):
        key = (stored.recording_id, stored.result_id, *key)
        with self._lock:
            cached = self._exports.get(key)
        if cached is not None:
            return cached
        value = build()
        with self._lock:
            if len(self._exports) > 3 * EXPORTS_KEPT:
                self._exports.clear()
            if stored in self._history.get(stored.recording_id, ()):  # not deleted meanwhile
                self._exports[key] = value
        return value

    def trajectory(
        self, recording_id: str, result_id: str | None = None, export: ExportConfig | None = None
    ) -> RobotTrajectory:
        """The robot-ready trajectory of an optimization (default the latest): placement, time law,
        joints and limit ratios (app.robot.robot_trajectory).

        Args:
            export: how to export; default: the time law and speed of the optimization, at the
                recording's current placement.
        """
        stored = self.result(recording_id, result_id)
        config = self._export_config(stored, export)
        return self._cached(stored, (config, "trajectory"), lambda: robot_trajectory(stored.result, config))

    def report(self, recording_id: str, result_id: str | None = None, export: ExportConfig | None = None) -> dict:
        """The optimization report with the export's keys (time_law, duration_s, limit_ratios, ...)."""
        stored = self.result(recording_id, result_id)
        return stored.report() | self.trajectory(recording_id, stored.result_id, export).report()

    def trajectory_csv(
        self,
        recording_id: str,
        rate_hz: float | None = None,
        joints: bool = True,
        result_id: str | None = None,
        export: ExportConfig | None = None,
    ) -> str:
        """The trajectory CSV of an optimization (default the latest), at the timing's samples or a rate."""
        stored = self.result(recording_id, result_id)
        config = self._export_config(stored, export, rate_hz=rate_hz, joints=joints)
        return self._cached(
            stored,
            (config, "csv"),
            lambda: trajectory_csv(self.trajectory(recording_id, stored.result_id, config).columns),
        )

    def trajectory_mcap(
        self,
        recording_id: str,
        rate_hz: float | None = None,
        result_id: str | None = None,
        export: ExportConfig | None = None,
    ) -> bytes:
        """The trajectory as ROS 2 MCAP (JointTrajectory and Path) of an optimization (default the latest)."""
        from app.io.mcap import trajectory_mcap

        stored = self.result(recording_id, result_id)
        config = self._export_config(stored, export, rate_hz=rate_hz)

        def build() -> bytes:
            trajectory = self.trajectory(recording_id, stored.result_id, config)
            metadata = {"recording_id": recording_id, "result_id": stored.result_id} | trajectory.report()
            return trajectory_mcap(
                trajectory.columns, trajectory.joint_velocities, trajectory.joint_accelerations, metadata
            )

        return self._cached(stored, (config, "mcap"), build)


_PARSE_IN_PROCESS_CHARS = 4 * 2**20  # larger texts are parsed in a child process
_PARSER: ProcessPoolExecutor | None = None
_PARSER_LOCK = threading.Lock()


def _parse(parse, text: str):
    """parse(text), in a child process for large texts.

    Parsing millions of rows is Python work that holds the GIL; in a thread of this process it
    would starve the server's event loop (the page and /api/health would stall for seconds).
    """
    global _PARSER
    if len(text) < _PARSE_IN_PROCESS_CHARS:
        return parse(text)
    with _PARSER_LOCK:
        if _PARSER is None:
            _PARSER = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        pool = _PARSER
    return pool.submit(parse, text).result()
