"""What the user asked for: written by the panels' callbacks, read once per tick by the loop.

Viser runs plain ``def`` callbacks in a thread pool, so callbacks never touch the simulation or
the scene: they record an intent here under one lock. Continuous intents (the hand's target,
the stiffness slider) hold the latest value; one-shot requests (typed: :mod:`app.gui.requests`)
queue in order and are taken by the loop all at once. A request sets ``wake``, so the loop answers
it at once instead of at its next fixed tick; continuous intents wait for the tick.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

__all__ = ["Intents"]


@dataclass
class Intents:
    """The latest continuous intents and the queue of one-shot requests.

    Attributes:
        target_position: Shape (3,), where the user dragged the virtual hand [m], or None.
        target_wxyz: Shape (4,), its orientation (unit quaternion w, x, y, z), or None.
        stiffness: the stiffness slider, in [0, 1].
        source: where the stiffness comes from (a name of the stiffness panel's sources).
        replay_file: the recording whose sEMG is replayed.
        replay_playing: whether the replay runs.
        simulated_human: whether tremor and involuntary jerks are added to the hand.
        teach_orientation: whether the hand turns the tool (else its orientation is locked).
        recording: whether a take is being recorded.
        mode: ``"teach"`` or ``"guide"``.
        guide_method: the phase law of guidance (``"lqt"``, ``"gn"`` or ``"vm"``).
    """

    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    wake: threading.Event = field(default_factory=threading.Event, repr=False)
    target_position: np.ndarray | None = None
    target_wxyz: np.ndarray | None = None
    stiffness: float = 0.0
    source: str = "slider"
    replay_file: str | None = None
    replay_playing: bool = False
    simulated_human: bool = False
    teach_orientation: bool = False
    recording: bool = False
    mode: str = "teach"
    guide_method: str = "lqt"
    _requests: list = field(default_factory=list, repr=False)

    def set(self, **values: Any) -> None:
        """Set continuous intents (names of this dataclass's fields)."""
        with self.lock:
            for name, value in values.items():
                if name.startswith("_") or not hasattr(self, name):
                    raise AttributeError(f"no intent named {name!r}")
                setattr(self, name, value)

    def request(self, request) -> None:
        """Queue a one-shot request (an instance of a class of :mod:`app.gui.requests`) for the loop."""
        with self.lock:
            self._requests.append(request)
        self.wake.set()

    def take(self) -> tuple[dict[str, Any], list]:
        """A copy of the continuous intents and the queued requests (the queue is emptied)."""
        with self.lock:
            snapshot = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}
            snapshot.pop("lock")
            snapshot.pop("wake")
            requests, self._requests = self._requests, []
        return snapshot, requests

    def pending(self) -> bool:
        """Whether one-shot requests wait for the loop."""
        with self.lock:
            return bool(self._requests)
