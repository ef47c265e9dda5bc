"""The teaching stiffness each tick: the slider, a replayed sEMG file or another source (the live stream).

Owned by the GUI loop. The replay's file is loaded by a worker (:mod:`app.gui.replay`); until it
arrives, and whenever a source has no data, the slider's value is used.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from app.gui.replay import Replay
from app.gui.worker import Outcome

__all__ = ["StiffnessReader"]


class StiffnessReader:
    """Reads sigma from the chosen source and shows it (the gauge, its number and colour, the replay's position).

    Args:
        gui: the StudioGui (its studio, loader worker, Stiffness panel and status line).
    """

    def __init__(self, gui) -> None:
        self.gui = gui
        self.replay = Replay(gui.studio)
        self.sources: dict[str, Callable[[], float | None]] = {}  # besides the slider and the replay
        self.source = "slider"  # the source of the last tick
        self.value = 0.0  # sigma of the last tick

    def read(self, intents: dict, elapsed: float) -> float:
        """sigma for this tick (advancing a playing replay by ``elapsed``)."""
        self.source = intents["source"]
        self.value = self._read(intents, elapsed)
        return self.value

    def _read(self, intents: dict, elapsed: float) -> float:
        slider = float(intents["stiffness"])
        if self.source in self.sources:
            sigma = self.sources[self.source]()
            return slider if sigma is None else float(np.clip(sigma, 0.0, 1.0))
        if self.source != "sEMG replay":
            return slider
        file = self.gui.id_of(intents["replay_file"])
        if self.replay.want(file):
            self.gui.loader.submit("replay", lambda: self.replay.load(file), tag=file)
        sigma = self.replay.stiffness(file, intents["replay_playing"], elapsed)
        return slider if sigma is None else sigma

    def show(self, intents: dict, tick: int) -> None:
        """The stiffness bar: its value, its number and its colour on the precision scale; the replay's position."""
        panel, sigma = self.gui.stiffness, self.value
        if panel.gauge.value != round(100.0 * sigma, 1):
            panel.gauge.value = round(100.0 * sigma, 1)
            panel.gauge.color = "blue" if sigma < 1 / 3 else ("yellow" if sigma < 2 / 3 else "red")
            word = "relaxed" if sigma < 1 / 3 else ("intermediate" if sigma < 2 / 3 else "stiff")
            panel.gauge_text.content = f"sigma = {sigma:.2f} ({word})"
        replay = self.replay
        if tick % 10 == 0 and intents["source"] == "sEMG replay" and replay.t is not None:
            position = round(replay.time, 1)
            if panel.seek.value != position:
                panel.seek.value = position  # the loop's write: no Seek request comes back
            if intents["replay_playing"]:
                self.gui.set_status(f"replaying the sEMG of {replay.file}: {position:.1f} of {replay.duration:.0f} s")

    def replay_loaded(self, outcome: Outcome) -> None:
        if outcome.error is not None:
            self.gui.set_status(f"sEMG replay of {outcome.tag}: {outcome.error}")
            return
        self.replay.loaded(outcome.value)
        self.gui.stiffness.seek.max = self.replay.duration
        self.gui.set_status(f"replaying the sEMG of {outcome.tag} ({self.replay.duration:.0f} s): press Play")
