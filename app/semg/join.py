"""A raw sEMG recording, and the join of its stiffness onto a demonstration's samples."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.demonstration import Demonstration
from app.semg.calibration import Calibration, stiffness_at
from app.semg.estimate import stiffness_from_semg

__all__ = ["SemgRecording", "semg_stiffness_for_demonstration"]


@dataclass(frozen=True)
class SemgRecording:
    """A raw sEMG recording.

    Attributes:
        t: Shape (n,), sample times [s].
        signal: Shape (n, channels), raw values in the device's unit.
        rate_hz: sampling rate [Hz].
        channel_names: the column names.
        timed: the file had a t column (its times gave the rate), as opposed to a rate given with it.
    """

    t: np.ndarray
    signal: np.ndarray
    rate_hz: float
    channel_names: list[str]
    timed: bool = True


def semg_stiffness_for_demonstration(
    demo: Demonstration, recording: SemgRecording, calibration: Calibration, alignment: str = "centred"
) -> Demonstration:
    """The demonstration with its stiffness taken from an sEMG recording on the same clock.

    Every other column (tolerances, weights, orientation) is kept; alignment is that of
    :func:`stiffness_from_semg`.
    """
    sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration, alignment)
    return demo.with_stiffness(stiffness_at(recording.t, sigma, demo.t))
