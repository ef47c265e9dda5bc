"""Background work for the GUI loop: optimizations, executions, exports.

A :class:`Worker` runs jobs one at a time in its own thread and hands every outcome back to the
loop through a queue (the loop drains it each tick and is the only one to touch the scene). A
job that fails with one of the project's errors gives its message; anything else is a bug: it is
logged with its traceback and reported as an internal error, never swallowed.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.errors import TeachingError

__all__ = ["Outcome", "Worker"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Outcome:
    """The end of one job.

    Attributes:
        kind: what the job was (``"optimize"``, ``"execute"``, ``"export"``...).
        tag: what the caller attached to it (e.g. the recording id and settings).
        value: the job's return value (None when it failed).
        error: the message for the user when it failed, else None.
        seconds: wall time of the job [s].
    """

    kind: str
    tag: Any
    value: Any
    error: str | None
    seconds: float


class Worker:
    """One thread that runs submitted jobs in order and queues their outcomes.

    Args:
        name: the thread's name (shown in logs).
        outcomes: the queue outcomes go to (shared by the loop's workers).
        wake: set after each outcome is queued, so the loop takes it at once.
    """

    def __init__(self, name: str, outcomes: queue.Queue, wake: threading.Event | None = None) -> None:
        self.outcomes = outcomes
        self._wake = wake
        self._jobs: queue.Queue = queue.Queue()
        self._busy: dict[str, int] = {}
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, kind: str, job: Callable[[], Any], tag: Any = None) -> None:
        """Run ``job()`` after the jobs already submitted."""
        with self._lock:
            self._busy[kind] = self._busy.get(kind, 0) + 1
        self._jobs.put((kind, job, tag))

    def busy(self, kind: str) -> bool:
        """Whether a job of this kind is queued or running."""
        with self._lock:
            return self._busy.get(kind, 0) > 0

    def stop(self, timeout: float = 2.0) -> None:
        self._jobs.put(None)
        self._thread.join(timeout)

    def _run(self) -> None:
        while (item := self._jobs.get()) is not None:
            kind, job, tag = item
            start = time.perf_counter()
            value, error = None, None
            try:
                value = job()
            except TeachingError as failure:
                error = str(failure)
            except Exception as failure:  # a bug: keep the traceback, tell the user, keep working
                logger.exception("studio %s job failed", kind)
                error = f"internal error ({type(failure).__name__}: {failure}); the traceback is in the log"
            with self._lock:
                self._busy[kind] -= 1
            self.outcomes.put(Outcome(kind, tag, value, error, time.perf_counter() - start))
            if self._wake is not None:
                self._wake.set()
