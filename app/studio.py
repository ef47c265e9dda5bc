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

import contextlib
import functools
import json
import logging
import multiprocessing
import os
import secrets
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

from app.errors import BudgetExceededError, BusyError, SignalError, StorageError, TeachingError
from app.io import parse_demonstration_csv, parse_semg_csv, write_json
from app.io.report import trajectory_csv_chunks
from app.io.semg import MissingRateError, check_calibration_length
from app.lsl import LiveLink
from app.recordings import NotFoundError, Recording, RecordingStore
from app.results import ORIGINS, ByteCache, ResultStore
from app.robot import ExportConfig, Placement, RobotTrajectory
from app.robot.export_size import check_export_size
from app.robot.placed_path import joint_path, path_bytes
from app.robot.timed_path import TimedPath, timed_path
from app.selection import SharedSelection
from app.semg import Calibration, CalibrationResult, calibrate, semg_stiffness_for_demonstration
from app.splines import Demonstration, OptimizationConfig, OptimizationResult, TrajectoryOptimizer

__all__ = ["CALIBRATION_FILE", "Export", "StoredResult", "Studio"]

log = logging.getLogger(__name__)

CALIBRATION_FILE = "calibration.json"  # the current calibration, in the user's recordings folder
TIMED_BYTES = 256 * 2**20  # joint paths (the IK per result) and timed paths (per time law) kept, each at most
EXPORTS_BYTES = 256 * 2**20  # export files (CSV, MCAP) kept in memory
EXPORT_KEPT_BYTES = 16 * 2**20  # a larger export is written on the fly, a block of rows at a time, never kept
EXPORT_WAIT_S = 30.0  # an export waits at most this long for a free slot (the optimizations' slots)
LARGE_EXPORT_ROWS = 200_000  # an MCAP of more rows (or a CSV written while it is sent) is a large export
LARGE_EXPORTS = 2  # large exports made at once; more are answered BusyError (503)
_CSV_ROW_BYTES = 20  # bytes per value of a trajectory CSV row (%.17g and a comma), for the size estimate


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
        origin: who asked for it: ``"api"`` (an HTTP caller) or ``"scene"`` (the 3D scene).
    """

    result_id: str
    recording_id: str
    result: OptimizationResult
    created: str
    seconds: float
    export: ExportConfig = ExportConfig()
    origin: str = "api"

    def report(self) -> dict:
        """The report JSON (docs/formats.md) with this result's identity and the export asked with it
        (``export``: time law, speed; the export's figures come with report.json and the downloads)."""
        report = self.result.report()
        report["J2"] = _roughness(report["J2"])
        if isinstance(report.get("orientation"), dict):
            report["orientation"]["J2"] = _roughness(report["orientation"]["J2"])
        asked = {"time_law": self.export.time_law.value, "speed": self.export.speed}
        return report | {"result_id": self.result_id, "recording_id": self.recording_id, "export": asked}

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
            "J2": _roughness(position.J2),
            "seconds": self.seconds,
            "compute_seconds": self.result.compute_seconds,
            "origin": self.origin,
        }


def _roughness(j2: float) -> float:
    """J2 as shown: an integral of a square is >= 0, so a rounding residue below 0 (-2e-15) shows as 0."""
    return max(float(j2), 0.0)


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
        self._results = ResultStore()  # every result by id: callers' kept >= 10 min, the scene's apart
        self._paths = ByteCache(TIMED_BYTES, path_bytes)  # (recording, result, placement, joints) -> the IK's path
        self._timed = ByteCache(TIMED_BYTES, lambda timed: timed.nbytes)  # (recording, result, timing) -> TimedPath
        self._files = ByteCache(EXPORTS_BYTES, len, EXPORT_KEPT_BYTES)  # (..., rate, kind) -> CSV or MCAP bytes
        self._placements: dict[str, Placement] = {}  # placements of read-only samples (not saved)
        self._generation: dict[str, int] = {}  # bumped on delete: late results of a deleted recording are dropped
        self._slots = threading.BoundedSemaphore(max_running)
        self._large_exports = threading.BoundedSemaphore(LARGE_EXPORTS)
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
        recording = _parse(functools.partial(parse_semg_csv, rate_hz=rate_hz), text)  # a large file: in a child
        check_calibration_length(recording)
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
            try:
                recording = _parse(parse_semg_csv, semg_text)
            except MissingRateError:
                raise SignalError(
                    "the sEMG file has no t column; the sEMG of a recording needs one, on the demonstration's clock"
                ) from None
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
            self._results.drop(recording_id)
        self._paths.forget(lambda key: key[0] == recording_id)
        self._timed.forget(lambda key: key[0] == recording_id)
        self._files.forget(lambda key: key[0] == recording_id)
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

    @contextlib.contextmanager
    def _admission(self, budget_s: float, what: str):
        """One of max_running slots, waited for at most budget_s among at most max_waiting others.

        Raises:
            BusyError: max_running jobs run and max_waiting wait already (at once, with Retry-After).
            BudgetExceededError: no slot freed within budget_s.
        """
        if not self._admitted.acquire(blocking=False):
            raise BusyError(
                f"the studio is busy with other optimizations and exports; try {what} again in a moment", 2.0
            )
        try:
            if not self._slots.acquire(timeout=budget_s):
                raise BudgetExceededError(f"no slot for {what} became free within the time budget of {budget_s:g} s")
            try:
                yield
            finally:
                self._slots.release()
        finally:
            self._admitted.release()

    def optimize(
        self,
        recording_id: str,
        config: OptimizationConfig,
        export: ExportConfig | None = None,
        place: Placement | None = None,
        origin: str = "api",
    ) -> StoredResult:
        """Optimize a recording on the bounded pool; the result becomes its latest.

        Returns as soon as the splines are solved: the robot's part of the result (IK, time law, limit
        ratios) is computed on its first export or report (:meth:`timed`), once per time law.

        Args:
            export: the time law and speed of this result's exports (default: the demonstration's timing).
            place: a new placement of the recording, saved with it before the optimization (None: unchanged).
            origin: ``"api"`` (an HTTP caller: its result stays downloadable for at least 10 minutes) or
                ``"scene"`` (the 3D scene's own optimizations, kept apart: they never evict a caller's).

        Raises:
            BusyError: max_running optimizations run and max_waiting wait already.
            BudgetExceededError: no slot freed, or the optimization did not finish, within the budget.
        """
        if origin not in ORIGINS:
            raise ValueError(f"origin must be one of {', '.join(ORIGINS)}, got {origin!r}")
        start = time.perf_counter()
        with self._lock:
            generation = self._generation.get(recording_id, 0)
        demo = self.demonstration(recording_id, config.semg_alignment)
        if place is not None:
            self.set_placement(recording_id, place)
        with self._admission(config.time_budget_s, "the optimization"):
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
        stored = StoredResult(
            result_id=secrets.token_hex(6),
            recording_id=recording_id,
            result=result,
            created=datetime.now(UTC).isoformat(timespec="milliseconds"),
            seconds=time.perf_counter() - start,
            export=export or ExportConfig(),
            origin=origin,
        )
        with self._lock:
            if self._generation.get(recording_id, 0) != generation:
                raise NotFoundError(f"recording {recording_id!r} was deleted while it was being optimized")
            self._results.add(stored, origin)
        self._notify("optimized", recording_id)
        return stored

    def history(self, recording_id: str) -> list[StoredResult]:
        """The latest optimizations of a recording (HISTORY_LENGTH at most, both origins), oldest first."""
        self.store.check_id(recording_id)
        return self._results.history(recording_id)

    def result(self, recording_id: str, result_id: str | None = None) -> StoredResult:
        """One optimization of a recording: the given id, or the latest (the last to finish)."""
        self.store.check_id(recording_id)
        if result_id is not None:
            stored = self._results.get(recording_id, result_id)
            if stored is not None:
                return stored
            self.store.entry(recording_id)  # 404 for the recording first
            raise NotFoundError(
                f"recording {recording_id!r} has no optimization {str(result_id)[:40]!r} (a result is kept at "
                "least 10 minutes after it was made, and while it is among the recording's latest 20)"
            )
        stored = self._results.latest(recording_id)
        if stored is None:
            self.store.entry(recording_id)  # 404 if the recording does not exist
            raise NotFoundError(f"recording {recording_id!r} has not been optimized yet: optimize it first")
        return stored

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

    @staticmethod
    def _timing_key(config: ExportConfig) -> tuple:
        """What a timed path depends on: placement, time law (and speed, for constant-speed), joints."""
        speed = config.speed if config.time_law.value == "constant-speed" else None
        return (config.placement, config.time_law, speed, config.joints)

    def timed(self, stored: StoredResult, config: ExportConfig) -> TimedPath:
        """The robot's part of a result under a time law: computed once (inside the optimizations'
        admission limit), then sampled at any rate.

        Raises:
            InvalidParameterError: the export is too large for its parameters (before any IK).
            BusyError, BudgetExceededError: as :meth:`optimize`, when it must be computed.
        """
        key = (stored.recording_id, stored.result_id, *self._timing_key(config))
        hit = self._timed.peek(key)
        if hit is not None:
            return hit
        check_export_size(stored.result, config)  # from the parameters alone, before the IK
        kept = lambda: self._results.contains(stored)  # noqa: E731 (a result deleted meanwhile keeps nothing)
        path_key = (stored.recording_id, stored.result_id, config.placement, config.joints)

        def build() -> TimedPath:
            with self._admission(EXPORT_WAIT_S, "the export"):
                path = self._paths.get(
                    path_key, lambda: joint_path(stored.result, config.placement, config.joints), kept
                )
                return timed_path(stored.result, config, path=path)

        return self._timed.get(key, build, kept)

    def export(
        self,
        recording_id: str,
        result_id: str | None,
        kind: str,
        rate_hz: float | None = None,
        export: ExportConfig | None = None,
    ) -> Export:
        """One export of a result, found by one lookup: its report part, and the file (whole, or in blocks
        for a large CSV).

        Args:
            kind: ``csv``, ``mcap`` or ``report`` (the report alone).
            export: the time law, speed and placement (default: the result's, at the current placement).
        """
        return self.export_of(self.result(recording_id, result_id), kind, rate_hz, export)

    def export_of(
        self, stored: StoredResult, kind: str, rate_hz: float | None = None, export: ExportConfig | None = None
    ) -> Export:
        """:meth:`export` of a result already looked up (a request looks its result up once)."""
        recording_id = stored.recording_id
        config = self._export_config(stored, export, rate_hz=rate_hz)
        check_export_size(stored.result, config)
        timed = self.timed(stored, config)
        report = timed.report(config.rate_hz)
        if kind == "report":
            return Export(stored, config, stored.report() | report, None, None)
        key = (recording_id, stored.result_id, *self._timing_key(config), config.rate_hz, kind)
        body = self._files.peek(key)
        if body is not None:
            return Export(stored, config, report, body, None)
        rows = report["n_trajectory_samples"]
        if kind == "csv":
            width = len(next(timed.blocks(config.rate_hz, rows=1))[0])
            chunks = trajectory_csv_chunks(block[0] for block in timed.blocks(config.rate_hz))
            if rows * width * _CSV_ROW_BYTES > EXPORT_KEPT_BYTES:  # written while it is sent, a block at a time
                return Export(stored, config, report, None, self._large_stream(chunks))
            body = b"".join(chunks)
        elif kind == "mcap":
            from app.io.mcap import trajectory_mcap

            with self._large(rows > LARGE_EXPORT_ROWS):
                trajectory = timed.trajectory(config.rate_hz)
                metadata = {"recording_id": recording_id, "result_id": stored.result_id} | report
                body = trajectory_mcap(
                    trajectory.columns, trajectory.joint_velocities, trajectory.joint_accelerations, metadata
                )
        else:
            raise ValueError(f"unknown export kind {kind!r}")
        self._files.put(key, body, lambda: self._results.contains(stored))
        return Export(stored, config, report, body, None)

    @contextlib.contextmanager
    def _large(self, large: bool = True):
        """One of LARGE_EXPORTS places for an export of many rows (their memory and minutes of CPU add up).

        Raises:
            BusyError: LARGE_EXPORTS large exports are being made already.
        """
        if not large:
            yield
            return
        if not self._large_exports.acquire(blocking=False):
            raise BusyError(f"{LARGE_EXPORTS} large exports are being written already; try again in a moment", 5.0)
        try:
            yield
        finally:
            self._large_exports.release()

    def _large_stream(self, chunks: Iterator[bytes]) -> Iterator[bytes]:
        """The chunks of a large export, holding one of the large exports' places until they are all sent."""
        if not self._large_exports.acquire(blocking=False):
            raise BusyError(f"{LARGE_EXPORTS} large exports are being written already; try again in a moment", 5.0)

        def stream() -> Iterator[bytes]:
            try:
                yield from chunks
            finally:
                self._large_exports.release()

        return stream()

    def trajectory(
        self, recording_id: str, result_id: str | None = None, export: ExportConfig | None = None
    ) -> RobotTrajectory:
        """The robot-ready trajectory of an optimization (default the latest): placement, time law,
        joints and limit ratios (app.robot.robot_trajectory), sampled at the export's rate.

        Args:
            export: how to export; default: the time law and speed of the optimization, at the
                recording's current placement.
        """
        stored = self.result(recording_id, result_id)
        config = self._export_config(stored, export)
        return self.timed(stored, config).trajectory(config.rate_hz)

    def report(self, recording_id: str, result_id: str | None = None, export: ExportConfig | None = None) -> dict:
        """The optimization report with the export's keys (time_law, duration_s, limit_ratios, ...)."""
        rate = export.rate_hz if export is not None else None
        return self.export(recording_id, result_id, "report", rate, export).report

    def trajectory_csv(
        self,
        recording_id: str,
        rate_hz: float | None = None,
        joints: bool = True,
        result_id: str | None = None,
        export: ExportConfig | None = None,
    ) -> str:
        """The trajectory CSV of an optimization (default the latest), at the timing's samples or a rate."""
        if not joints:
            stored = self.result(recording_id, result_id)
            export = self._export_config(stored, export, joints=False)
        made = self.export(recording_id, result_id, "csv", rate_hz, export)
        return (made.body if made.body is not None else b"".join(made.chunks)).decode("ascii")

    def trajectory_mcap(
        self,
        recording_id: str,
        rate_hz: float | None = None,
        result_id: str | None = None,
        export: ExportConfig | None = None,
    ) -> bytes:
        """The trajectory as ROS 2 MCAP (JointTrajectory and Path) of an optimization (default the latest)."""
        return self.export(recording_id, result_id, "mcap", rate_hz, export).body


@dataclass(frozen=True)
class Export:
    """One export of a result (:meth:`Studio.export`).

    Attributes:
        stored: the result it comes from.
        config: the export's time law, speed, placement, rate and joints.
        report: the export's part of the report at this rate (the whole report for ``report``).
        body: the file's bytes, or None when it is written in blocks.
        chunks: the file's bytes a block of rows at a time (a large CSV), else None.
    """

    stored: StoredResult
    config: ExportConfig
    report: dict
    body: bytes | None
    chunks: Iterator[bytes] | None


_PARSE_IN_PROCESS_CHARS = 4 * 2**20  # larger texts are parsed in a child process
_PARSER: ProcessPoolExecutor | None = None
_PARSER_LOCK = threading.Lock()
_ORPHAN_POLL_S = 0.2  # how often the parser's child looks whether the studio is still there


def _watch_parent(parent: int) -> None:
    """In the parser's child: exit as soon as the studio that started it is gone (killed, even by SIGKILL).

    A thread polls the parent's pid: when the parent dies, the child is re-parented and os.getppid()
    changes. (PR_SET_PDEATHSIG would fire when the *thread* that spawned the child ends, and the
    studio spawns it from a worker thread that may end while the studio runs.) Once the child is
    gone, multiprocessing's resource tracker sees its pipe close and ends too.
    """

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_ORPHAN_POLL_S)
        os._exit(0)

    if os.getppid() != parent:
        os._exit(0)
    threading.Thread(target=watch, name="studio-parent-watch", daemon=True).start()


def _parse(parse, text: str):
    """parse(text), in a child process for large texts.

    Parsing millions of rows is Python work that holds the GIL; in a thread of this process it
    would starve the server's event loop (the page and /api/health would stall for seconds). The
    child ends with the studio (:func:`_watch_parent`).
    """
    global _PARSER
    if len(text) < _PARSE_IN_PROCESS_CHARS:
        return parse(text)
    for attempt in range(2):
        with _PARSER_LOCK:
            if _PARSER is None:
                _PARSER = ProcessPoolExecutor(
                    max_workers=1,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_watch_parent,
                    initargs=(os.getpid(),),
                )
            pool = _PARSER
        try:
            return pool.submit(parse, text).result()
        except BrokenProcessPool:  # the child was killed (out of memory, say): a new one, once
            with _PARSER_LOCK:
                if _PARSER is pool:
                    _PARSER = None
            if attempt:
                raise StorageError("the file could not be parsed: its parser process ended; try again") from None
    raise AssertionError("unreachable")
