"""How much heavy work the studio does at once: optimizations and exports' robot parts, and large exports.

At most ``max_running`` jobs run at once (two cores), ``max_waiting`` more may wait, and any further
caller gets :class:`BusyError` at once instead of waiting past its time budget. A large export (many
rows: its memory and minutes of CPU add up) takes one of LARGE_EXPORTS places besides.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator

from app.errors import BudgetExceededError, BusyError

__all__ = ["LARGE_EXPORTS", "Admission", "LargeExports"]

LARGE_EXPORTS = 2  # large exports made at once; more are answered BusyError (503)


class Admission:
    """Slots for optimizations and the exports' robot parts.

    Args:
        max_running: jobs that may run at once.
        max_waiting: jobs that may wait for a free slot; more are refused with BusyError.
    """

    def __init__(self, max_running: int = 2, max_waiting: int = 4) -> None:
        self._slots = threading.BoundedSemaphore(max_running)
        self._admitted = threading.BoundedSemaphore(max_running + max_waiting)

    @contextlib.contextmanager
    def slot(self, budget_s: float, what: str):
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


class LargeExports:
    """The places for exports of many rows (LARGE_EXPORTS)."""

    def __init__(self, places: int = LARGE_EXPORTS) -> None:
        self.count = places
        self._places = threading.BoundedSemaphore(places)

    def _take(self) -> None:
        if not self._places.acquire(blocking=False):
            raise BusyError(f"{self.count} large exports are being written already; try again in a moment", 5.0)

    @contextlib.contextmanager
    def held(self, large: bool = True):
        """One place while an export of many rows is made (nothing for a small one).

        Raises:
            BusyError: every place is taken.
        """
        if not large:
            yield
            return
        self._take()
        try:
            yield
        finally:
            self._places.release()

    def stream(self, chunks: Iterator[bytes]) -> Iterator[bytes]:
        """The chunks of a large export, holding a place until they are all sent.

        Raises:
            BusyError: every place is taken (at once, before the first chunk).
        """
        self._take()

        def stream() -> Iterator[bytes]:
            try:
                yield from chunks
            finally:
                self._places.release()

        return stream()
