"""The sEMG replay as a stiffness source: loaded in a worker, read by the loop each tick.

Loading a replay reads, parses and filters a recording's sEMG (seconds for a long take), so the
loop never does it: it asks :meth:`Replay.want` and a worker runs :meth:`Replay.load`; the outcome
comes back through the loop (:meth:`Replay.loaded`). Until then the slider's stiffness is used.
"""

from __future__ import annotations

import numpy as np

from app.errors import TeachingError

__all__ = ["Replay"]


class Replay:
    """The replayed file's stiffness profile, its position and whether it plays.

    Args:
        studio: the studio (its recordings and calibration).
    """

    def __init__(self, studio) -> None:
        self.studio = studio
        self.file: str | None = None  # the recording replayed (loaded)
        self.t: np.ndarray | None = None
        self.sigma: np.ndarray | None = None
        self.time = 0.0
        self._asked: str | None = None  # loading or loaded, or failed: not asked again until it changes

    def want(self, recording_id: str | None) -> bool:
        """Whether this recording must be loaded now (it is not loaded, loading or failed already)."""
        if not recording_id or recording_id == self._asked:
            return False
        self._asked = recording_id
        return True

    def forget(self) -> None:
        """The calibration changed: load again on the next tick that replays."""
        self.file, self.t, self.sigma, self._asked = None, None, None, None

    def load(self, recording_id: str) -> tuple[str, np.ndarray, np.ndarray]:
        """(recording, t from 0 [s], sigma): runs in a worker (reads and filters the file once per version)."""
        from app.semg import stiffness_from_semg

        recording = self.studio.store.semg(recording_id)
        if recording is None:
            raise TeachingError(f"{recording_id} has no sEMG file")
        version = self.studio.calibration_version
        calibration = self.studio.calibration
        if calibration is None:
            raise TeachingError("upload an MVC calibration first (the page's MVC calibration form)")
        sigma = self.studio.store.parsed.get(
            ("replay", recording_id),
            (self.studio.store.semg_version(recording_id), version),
            lambda: stiffness_from_semg(recording.signal, recording.rate_hz, calibration),
        )
        return recording_id, recording.t - recording.t[0], sigma

    def loaded(self, value: tuple[str, np.ndarray, np.ndarray]) -> None:
        """The worker's result: replay it from its start."""
        self.file, self.t, self.sigma = value
        self.time = 0.0

    def stiffness(self, file: str | None, playing: bool, elapsed: float) -> float | None:
        """sigma now (advancing the replay by ``elapsed`` when playing), or None when that file is not loaded."""
        if self.t is None or file != self.file:
            return None
        if playing:
            self.time = (self.time + elapsed) % float(self.t[-1])
        return float(np.interp(self.time, self.t, self.sigma))

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if self.t is not None else 0.0
