"""Live re-optimization for the sliders: the newest value wins.

While a slider is dragged the panel asks for a new optimization every few milliseconds, faster
than some of them can finish. :class:`LiveOptimization` keeps at most one optimization in flight
and remembers only the newest wanted config besides it; when the one in flight ends, the newest
is started (the values in between are skipped). Every job carries a sequence number, and a result
is drawn only when it is newer than what is drawn (a restored History entry counts as the newest),
so a late result never replaces a newer picture. A config whose optimization failed, or whose
result could not be drawn, is not tried again until the wanted config changes (no retry storm).

Pure bookkeeping: no GUI, no threads (the loop calls it).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from app.splines import OptimizationConfig

__all__ = ["Job", "LiveOptimization", "same_config"]


def same_config(a: OptimizationConfig | None, b: OptimizationConfig | None) -> bool:
    """Whether two configs give the same optimization (the time budget a run was given aside)."""
    if a is None or b is None:
        return a is b
    # Field by field: a replace() would validate the whole config again.
    return all(getattr(a, f.name) == getattr(b, f.name) for f in fields(a) if f.compare and f.name != "time_budget_s")


@dataclass(frozen=True)
class Job:
    """One optimization submitted: its sequence number, recording and effective config."""

    seq: int
    recording_id: str
    config: OptimizationConfig


class LiveOptimization:
    """At most one optimization in flight plus the newest wanted one; results drawn newest first only."""

    def __init__(self) -> None:
        self.in_flight: Job | None = None
        self.drawn_seq = 0  # the sequence number of what is drawn
        self.submitted = 0  # jobs started
        self.skipped = 0  # results that arrived after a newer picture and were not drawn
        self._seq = 0
        self._failed: tuple[str, OptimizationConfig] | None = None

    def next_job(self, recording_id: str | None, wanted: OptimizationConfig, shown: OptimizationConfig | None):
        """The job to start now, or None (one is in flight, the shown result has these values, or they failed).

        Args:
            recording_id: the recording shown (None: nothing to optimize).
            wanted: the effective config wanted now (with the uniform stiffness applied where it applies).
            shown: the config of the result drawn, or None.
        """
        if recording_id is None or self.in_flight is not None:
            return None
        if same_config(shown, wanted):
            return None
        if self._failed is not None and self._failed[0] == recording_id and same_config(self._failed[1], wanted):
            return None
        self._seq += 1
        self.submitted += 1
        self.in_flight = Job(self._seq, recording_id, wanted)
        return self.in_flight

    def finished(self, job: Job, ok: bool) -> bool:
        """A job ended; returns whether its result is to be drawn (it succeeded and is newer than the picture)."""
        if self.in_flight is not None and self.in_flight.seq == job.seq:
            self.in_flight = None
        if not ok:
            self._failed = (job.recording_id, job.config)
            return False
        self._failed = None
        if job.seq <= self.drawn_seq:
            self.skipped += 1
            return False
        self.drawn_seq = job.seq
        return True

    def draw_failed(self, job: Job) -> None:
        """A job's result could not be drawn: it counts as failed (not asked again until the values change)."""
        self._failed = (job.recording_id, job.config)

    def drew_other(self) -> None:
        """Something newer than every job started so far was drawn (a restored or followed result)."""
        self.drawn_seq = self._seq

    def forget(self) -> None:
        """Another recording is shown: what is in flight will not be drawn, failures are forgotten."""
        self.drew_other()
        self._failed = None

    def failed(self, recording_id: str, config: OptimizationConfig) -> bool:
        """Whether this config's optimization of this recording failed last."""
        return self._failed is not None and self._failed[0] == recording_id and same_config(self._failed[1], config)
