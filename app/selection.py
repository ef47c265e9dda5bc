"""The selection the page and the 3D panel share: which recording, which parameters, which result.

One :class:`SharedSelection` belongs to the Studio (``studio.selection``). Either face changes it
(the panel from its loop, the page through ``PUT /api/selection``) and every listener hears of it,
so both show the same recording with the same parameters; the page hears through
``GET /api/events``. Core-free: plain values and a lock.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import asdict, dataclass, field, replace
from typing import Any

__all__ = ["Selection", "SharedSelection", "download_name", "result_file_name"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Selection:
    """What both faces show.

    Attributes:
        recording_id: the selected recording, or None.
        parameters: the optimization parameters by HTTP key, in SI units (e.g. ``{"rho_min": 0.005}``).
        result_id: the optimization shown (its exports are what the downloads give), or None.
        version: increments with every change.
        source: who made the last change (``"gui"``, ``"page"``).
    """

    recording_id: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    result_id: str | None = None
    version: int = 0
    source: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


class SharedSelection:
    """The current :class:`Selection` under one lock, with listeners called after each change.

    Listeners hear of the changes one at a time and in the order of their versions, even when the
    page (a server thread) and the panel (the GUI loop) change the selection at the same moment.
    They are called outside the selection's lock (``get`` works in them) and must be quick: the
    studio's only queue the change.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._notify = threading.RLock()  # held from a change to its last listener: versions in order
        self._current = Selection()
        self.listeners: list = []  # called with the new Selection, outside the lock

    def get(self) -> Selection:
        with self._lock:
            return self._current

    def update(self, source: str, **changes: Any) -> Selection:
        """Change some of recording_id, parameters (merged), result_id; listeners hear of real changes.

        Selecting another recording forgets the shown result unless one is given with it.
        """
        with self._notify:
            return self._update(source, changes)

    def _update(self, source: str, changes: dict[str, Any]) -> Selection:
        with self._lock:
            current = self._current
            values = {k: v for k, v in changes.items() if k in ("recording_id", "parameters", "result_id")}
            if "parameters" in values:
                values["parameters"] = {**current.parameters, **(values["parameters"] or {})}
            if values.get("recording_id", current.recording_id) != current.recording_id and "result_id" not in values:
                values["result_id"] = None
            candidate = replace(current, **values)
            if (candidate.recording_id, candidate.parameters, candidate.result_id) == (
                current.recording_id,
                current.parameters,
                current.result_id,
            ):
                return current
            self._current = replace(candidate, version=current.version + 1, source=source)
            selection = self._current
        for listener in list(self.listeners):
            try:
                listener(selection)
            except Exception:  # one broken listener must not silence the others
                log.exception("selection listener %r failed", listener)
        return selection


def download_name(
    recording_id: str,
    result_id: str,
    parameters: dict,
    suffix: str,
    rate_hz: float | None = None,
    time_law: str | None = None,
    speed: float | None = None,
) -> str:
    """The file name of an export, carrying the settings it was computed with.

    Example: ``course_3f2a_rho5-25mm_lambda1e-05_cylinder_scaled_100Hz_trajectory.csv``.

    Args:
        recording_id: the recording.
        result_id: the optimization exported.
        parameters: its parameters by HTTP key, SI units (rho_min, rho_max, lambda, constraint).
        suffix: ``"trajectory.csv"``, ``"report.json"``, ...
        rate_hz: the export rate, None for the demonstration's own times.
        time_law: the export's time law (each law gives another file), or None.
        speed: the constant-speed law's tool speed [m/s] (named with that law only).
    """
    rho = f"rho{parameters['rho_min'] * 1e3:g}-{parameters['rho_max'] * 1e3:g}mm"
    lam = f"lambda{parameters['lambda']:.0e}"
    law = f"_{time_law}" if time_law else ""
    if time_law == "constant-speed" and speed:
        law += f"-{speed:g}mps"
    rate = f"_{rate_hz:g}Hz" if rate_hz else ""
    return f"{recording_id}_{result_id}_{rho}_{lam}_{parameters['constraint']}{law}{rate}_{suffix}"


def result_file_name(stored, suffix: str, rate_hz: float | None = None, export=None) -> str:
    """:func:`download_name` of a stored result (``recording_id``, ``result_id``, ``result.config``).

    The one name both faces give a download: the API's ``Content-Disposition`` and the 3D panel's file.
    ``export``: the ExportConfig the file was computed with (its time law and speed are named), or None.
    """
    config = stored.result.config
    parameters = {
        "rho_min": config.rho_min,
        "rho_max": config.rho_max,
        "lambda": config.lam,
        "constraint": config.constraint.value,
    }
    law = export.time_law.value if export is not None else None
    speed = export.speed if export is not None else None
    return download_name(stored.recording_id, stored.result_id, parameters, suffix, rate_hz, law, speed)
