"""The one-shot requests the panels' callbacks record for the loop, one type each.

A callback (viser's thread pool) builds one of these and queues it (``Intents.request``); the loop
looks its handler up by type (``StudioGui._handlers``). ``client`` is the browser tab that asked,
where the answer goes to that tab only (a download, the camera).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Cancel",
    "Compare",
    "Discard",
    "Download",
    "Execute",
    "Frame",
    "Help",
    "LiveAction",
    "Optimize",
    "PanelValues",
    "Place",
    "Refused",
    "ResetHand",
    "Restore",
    "Save",
    "Seek",
    "Select",
    "SelectionChanged",
    "StudioEvent",
    "Toggle",
]


@dataclass(frozen=True)
class Select:
    """Show (and optimize) a recording."""

    recording_id: str


@dataclass(frozen=True)
class Save:
    """Store the take under this name."""

    name: str


@dataclass(frozen=True)
class Discard:
    """Forget the take."""


@dataclass(frozen=True)
class Optimize:
    """Apply these values now (Enter or the Optimize button); ``values`` are the panel's, in its units."""

    values: dict


@dataclass(frozen=True)
class PanelValues:
    """A slider moved: the panel's values (its units), applied live; the newest wins."""

    values: dict


@dataclass(frozen=True)
class Cancel:
    """Stop waiting for the optimization in flight: its result is not drawn, the shown one stays."""


@dataclass(frozen=True)
class Execute:
    """Run the ``"raw"`` demonstration or the ``"optimized"`` trajectory on the simulated Panda, or with a
    ``host`` through libfranka on the Franka (or franka-sim) there."""

    which: str
    host: str | None = None


@dataclass(frozen=True)
class Download:
    """Send one tab a file of the shown optimization: format suffix, the rate field (0 or empty: the timing's own
    samples), the time law and the speed field; ``confirmed``: over the limits, the user said download anyway."""

    fmt: str
    rate_hz: Any
    client: Any
    time_law: str | None = None
    speed: Any = None
    confirmed: bool = False


@dataclass(frozen=True)
class ResetHand:
    """Put the virtual hand back on the tool."""


@dataclass(frozen=True)
class Frame:
    """Point one tab's camera at the demonstration."""

    client: Any = None


@dataclass(frozen=True)
class Seek:
    """Jump the sEMG replay to this time [s]."""

    seconds: float


@dataclass(frozen=True)
class Toggle:
    """Show or hide one layer of the scene."""

    name: str
    visible: bool


@dataclass(frozen=True)
class Restore:
    """Show an earlier optimization (its History label) and put its values in the panel."""

    label: str | None


@dataclass(frozen=True)
class Compare:
    """Overlay an earlier optimization (its History label), or remove the overlay (None)."""

    label: str | None


@dataclass(frozen=True)
class SelectionChanged:
    """The page changed the shared selection: the scene follows it."""

    selection: Any


@dataclass(frozen=True)
class Refused:
    """A value from a browser was refused: say why (and put the widget back to ``undo = (handle, value)``)."""

    message: str
    undo: tuple | None = None


@dataclass(frozen=True)
class Place:
    """The placement gizmo moved (``done``: the drag ended, the placement is saved): its pose in the scene."""

    recording_id: str
    position: tuple
    wxyz: tuple
    done: bool


@dataclass(frozen=True)
class Help:
    """Open the first-run guide in one tab."""

    client: Any


@dataclass(frozen=True)
class StudioEvent:
    """The studio changed (``recording``, ``deleted``, ``optimized``, ``calibration``, ``placement``)."""

    event: str
    recording_id: str | None


@dataclass(frozen=True)
class LiveAction:
    """A button of the Live sEMG panel: ``run`` talks to the live link, off the loop (it may wait)."""

    name: str
    run: Callable[[], None]
