"""What the user asked for: written by the panels' callbacks, read once per tick by the loop.

Viser runs plain ``def`` callbacks in a thread pool, so callbacks never touch the simulation or
the scene: they record an intent here under one lock. Continuous intents (the hand's target,
the stiffness slider) hold the latest value; one-shot requests (save, select, execute...) queue
in order and are taken by the loop all at once.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

__all__ = ["Intents", "Request"]


@dataclass(frozen=True)
class Request:
    """A one-shot request: ``kind`` names it (``"select"``, ``"save"``, ...), ``value`` is its argument."""

    kind: str
    value: Any = None
    client: Any = None  # the viser client that asked, when the answer goes to that client only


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
    _requests: list[Request] = field(default_factory=list, repr=False)

    def set(self, **values: Any) -> None:
        """Set continuous intents (names of this dataclass's fields)."""
        with self.lock:
            for name, value in values.items():
                if name.startswith("_") or not hasattr(self, name):
                    raise AttributeError(f"no intent named {name!r}")
                setattr(self, name, value)

    def request(self, kind: str, value: Any = None, client: Any = None) -> None:
        """Queue a one-shot request for the next tick."""
        with self.lock:
            self._requests.append(Request(kind, value, client))

    def take(self) -> tuple[dict[str, Any], list[Request]]:
        """A copy of the continuous intents and the queued requests (the queue is emptied)."""
        with self.lock:
            snapshot = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}
            snapshot.pop("lock")
            requests, self._requests = self._requests, []
        return snapshot, requests
