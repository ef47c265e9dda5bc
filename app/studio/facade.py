"""The studio's state, shared by the HTTP API, the 3D GUI and every browser tab.

Every face of the app calls these methods, which call the numerical core: recordings, the current
MVC calibration, optimizations (with the fits kept between runs, so the sliders are live) and
exports.

Who owns what (threads):
- ``Studio`` is called from FastAPI's worker threads and from the GUI's worker thread at once.
  Its own fields (the results and their history, placements) are read and written only under
  ``self._lock``; the calibration (app.studio.calibration) and the export caches (app.studio.exports)
  have their own locks; methods return immutable values (frozen dataclasses, text).
- The optimizer (``TrajectoryOptimizer``) guards its fit caches with its own lock; at most
  ``max_running`` optimizations run at once (two cores), ``max_waiting`` more may wait, and any
  further caller gets BusyError at once instead of waiting past its time budget (app.studio.admission).
- The recordings folder (``RecordingStore``) serializes its writes with its own lock.
- Listeners (``self.listeners``) are called after a change, outside the lock, on the thread that
  made the change; the GUI's listener only queues the event for its own loop.
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

from app.errors import BudgetExceededError, SignalError
from app.io import parse_demonstration_csv, parse_semg_csv
from app.io.semg import MissingRateError
from app.lsl import LiveLink
from app.recordings import NotFoundError, Recording, RecordingStore
from app.results import ORIGINS, ResultStore
from app.robot import ExportConfig, Placement
from app.robot.timed_path import TimedPath
from app.selection import SharedSelection
from app.semg import Calibration, CalibrationResult, semg_stiffness_for_demonstration
from app.semg.filters import DEFAULT_MAINS_HZ
from app.splines import Demonstration, OptimizationConfig, TrajectoryOptimizer
from app.studio import parser
from app.studio.admission import Admission
from app.studio.calibration import CalibrationState
from app.studio.exports import ExportCache
from app.studio.stored import Export, StoredResult

__all__ = ["Studio"]

log = logging.getLogger(__name__)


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
        self.calibration_state = CalibrationState(store.root, store.mode)
        self._results = ResultStore()  # every result by id: callers' kept >= 10 min, the scene's apart
        self.admission = Admission(max_running, max_waiting)
        self.exports = ExportCache(self.admission, self._results.contains)
        self._placements: dict[str, Placement] = {}  # placements of read-only samples (not saved)
        self._generation: dict[str, int] = {}  # bumped on delete: late results of a deleted recording are dropped
        # the one live sEMG stream (LSL), which starts with the current calibration
        self.live = LiveLink(on_calibration=self.set_calibration_result, current_calibration=lambda: self.calibration)
        self.calibration_state.load()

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
        return self.calibration_state.calibration

    @property
    def calibration_version(self) -> int:
        """Increments with every new calibration (what was derived from sEMG is kept per version)."""
        return self.calibration_state.version

    def calibration_body(self) -> dict | None:
        """The calibration JSON with its warnings and envelope (for the page's plot), or None."""
        return self.calibration_state.body()

    def set_calibration_from_semg(
        self, text: str, rate_hz: float | None = None, mains_hz: float = DEFAULT_MAINS_HZ, persist: bool = True
    ) -> CalibrationResult:
        """Calibrate from an MVC recording and make it the current calibration.

        Args:
            text: the sEMG CSV.
            rate_hz: its rate if it has no t column.
            mains_hz: 50 or 60.
            persist: save it (atomically) as the calibration used after a restart.
        """
        return self.set_calibration_result(CalibrationState.from_semg(text, rate_hz, mains_hz), persist)

    def set_calibration_result(self, result: CalibrationResult, persist: bool = True) -> CalibrationResult:
        """Make a calibration (from a file or the live guided capture) the current one, also for the live stream."""
        self.calibration_state.set(result)
        self.live.set_calibration(result.calibration)
        if persist:
            self.calibration_state.save()
        self._notify("calibration")
        return result

    # Recordings ------------------------------------------------------------------------------

    def add_recording(
        self, demonstration_text: str, name: str | None = None, semg_text: str | None = None
    ) -> Recording:
        """Validate and store an uploaded demonstration (and its sEMG)."""
        demo = parser.parse_in_child(
            parse_demonstration_csv, demonstration_text
        )  # validates before anything is written
        if semg_text is not None:
            try:
                recording = parser.parse_in_child(parse_semg_csv, semg_text)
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
        self.exports.forget(recording_id)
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
        calibration, calibration_version = self.calibration_state.snapshot()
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
        with self.admission.slot(config.time_budget_s, "the optimization"):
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

    def timed(self, stored: StoredResult, config: ExportConfig) -> TimedPath:
        """The robot's part of a result under a time law (app.studio.exports.ExportCache.timed)."""
        return self.exports.timed(stored, config)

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
        return self.exports.export(stored, self._export_config(stored, export, rate_hz=rate_hz), kind)

    def report(self, recording_id: str, result_id: str | None = None, export: ExportConfig | None = None) -> dict:
        """The optimization report with the export's keys (time_law, duration_s, limit_ratios, ...)."""
        rate = export.rate_hz if export is not None else None
        return self.export(recording_id, result_id, "report", rate, export).report
