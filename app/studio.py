"""The studio's state, shared by the HTTP API and the 3D GUI (one owner, one lock).

Every face of the app calls these methods, which call the numerical core: recordings, the current
MVC calibration, optimizations (with the fits kept between runs, so the sliders are live) and
exports. All tabs and clients see one consistent state.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.errors import InvalidParameterError, SignalError
from app.recordings import NotFoundError, Recording, RecordingStore
from app.semg import Calibration, CalibrationResult, calibrate
from app.splines import Demonstration, OptimizationConfig, OptimizationResult, TrajectoryOptimizer
from app.io import parse_demonstration_csv, parse_semg_csv, trajectory_csv
from app.semg import semg_stiffness_for_demonstration

__all__ = ["Studio"]

MAX_TRAJECTORY_RATE = 2000.0  # Hz, the largest export rate


@dataclass
class Studio:
    """State of one running studio.

    Attributes:
        store: the recordings folder.
        calibration: the current MVC calibration (None until one is uploaded or loaded).
    """

    store: RecordingStore
    calibration: Calibration | None = None
    calibration_result: CalibrationResult | None = None
    optimizer: TrajectoryOptimizer = field(default_factory=TrajectoryOptimizer)
    _results: dict[str, OptimizationResult] = field(default_factory=dict)
    _exports: dict[tuple, tuple] = field(default_factory=dict)  # (id, rate, joints) -> (result, CSV text)
    _lock: threading.RLock = field(default_factory=threading.RLock)
    listeners: list = field(default_factory=list)  # called with (event, recording id) after changes

    @classmethod
    def open(cls, root: str | Path) -> Studio:
        return cls(RecordingStore(root))

    def _notify(self, event: str, recording_id: str | None = None) -> None:
        for listener in list(self.listeners):
            listener(event, recording_id)

    def set_calibration_from_semg(
        self, text: str, rate_hz: float | None = None, mains_hz: float = 50.0
    ) -> CalibrationResult:
        recording = parse_semg_csv(text, rate_hz)
        result = calibrate(recording.signal, recording.rate_hz, mains_hz)
        with self._lock:
            self.calibration, self.calibration_result = result.calibration, result
        self._notify("calibration")
        return result

    def add_recording(
        self, demonstration_text: str, name: str | None = None, semg_text: str | None = None
    ) -> Recording:
        demo = parse_demonstration_csv(demonstration_text)  # validates before anything is written
        if semg_text is not None:
            recording = parse_semg_csv(semg_text)
            if self.calibration is not None:
                semg_stiffness_for_demonstration(demo, recording, self.calibration)  # validates alignment
        elif demo.stiffness is None and demo.tolerance is None:
            raise InvalidParameterError(
                "the demonstration has neither a stiffness nor a tolerance column; add one, or upload its sEMG"
            )
        entry = self.store.add(demonstration_text, name, semg_text)
        self._notify("recording", entry.id)
        return entry

    def save_demonstration(self, demo: Demonstration, name: str) -> Recording:
        from app.io import demonstration_csv

        entry = self.store.add(demonstration_csv(demo), name)
        self._notify("recording", entry.id)
        return entry

    def delete_recording(self, recording_id: str) -> None:
        self.store.delete(recording_id)
        with self._lock:
            self._results.pop(recording_id, None)
        self._notify("deleted", recording_id)

    def demonstration(self, recording_id: str) -> Demonstration:
        """The demonstration, with stiffness from its sEMG when it has one and a calibration exists."""
        demo = self.store.demonstration(recording_id)
        semg = self.store.semg_text(recording_id)
        if semg is not None and (demo.stiffness is None or self.calibration is not None):
            if self.calibration is None:
                raise SignalError(
                    f"recording {recording_id!r} takes its stiffness from sEMG: upload an MVC calibration first"
                )
            demo = semg_stiffness_for_demonstration(demo, parse_semg_csv(semg), self.calibration)
        return demo

    def optimize(self, recording_id: str, config: OptimizationConfig) -> OptimizationResult:
        demo = self.demonstration(recording_id)
        result = self.optimizer.optimize(demo, config)
        with self._lock:
            self._results[recording_id] = result
        self._notify("optimized", recording_id)
        return result

    def latest(self, recording_id: str) -> OptimizationResult:
        self.store.check_id(recording_id)
        with self._lock:
            result = self._results.get(recording_id)
        if result is None:
            self.store.entry(recording_id)  # 404 if the recording does not exist
            raise NotFoundError(f"recording {recording_id!r} has not been optimized yet: POST .../optimize first")
        return result

    def trajectory_csv(self, recording_id: str, rate_hz: float | None = None, joints: bool = True) -> str:
        """The trajectory CSV of the latest optimization, at the demonstration's times or at a rate."""
        result = self.latest(recording_id)
        key = (recording_id, rate_hz, joints)
        with self._lock:
            cached = self._exports.get(key)
        if cached is not None and cached[0] is result:
            return cached[1]
        demo = result.demonstration
        times = None
        if rate_hz is not None:
            if not np.isfinite(rate_hz) or not 0 < rate_hz <= MAX_TRAJECTORY_RATE:
                raise InvalidParameterError(f"rate must be in (0, {MAX_TRAJECTORY_RATE:g}] Hz, got {rate_hz}")
            count = int(np.floor(demo.duration * rate_hz + 1e-9)) + 1
            times = demo.t[0] + np.arange(count) / rate_hz
        columns = result.sample(times)
        if joints:
            columns |= joint_columns(columns)
        text = trajectory_csv(columns)
        with self._lock:
            if len(self._exports) > 64:
                self._exports.clear()
            self._exports[key] = (result, text)
        return text


_MODEL_LOCK = threading.Lock()
_MODEL = None


def joint_columns(columns: dict) -> dict:
    """q1..q7 of the simulated Panda following trajectory columns (inverse kinematics)."""
    global _MODEL
    from app.robot import PandaModel, trajectory_ik
    from app.splines.orientation import rotation_matrices

    with _MODEL_LOCK:
        if _MODEL is None:
            _MODEL = PandaModel()
        model = _MODEL
        positions = np.c_[columns["x"], columns["y"], columns["z"]]
        rotations = None
        if "qw" in columns:
            rotations = rotation_matrices(np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]])
        q = trajectory_ik(model, positions, rotations)
    return {f"q{k + 1}": q[:, k] for k in range(7)}
