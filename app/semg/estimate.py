"""Hand stiffness from a raw sEMG recording (paper 000 eq. 1 after the Sec. IV-A chain)."""

from __future__ import annotations

import numpy as np

from app.errors import SignalError
from app.semg.calibration import Calibration, stiffness
from app.semg.filters import EmgChainConfig, envelope

__all__ = ["stiffness_from_semg"]


def stiffness_from_semg(signal, rate_hz: float, calibration: Calibration, alignment: str = "centred") -> np.ndarray:
    """Stiffness sigma at every sEMG sample from a raw recording and a calibration (eq. 1).

    Args:
        signal: Shape (n, channels), raw sEMG.
        rate_hz: its rate [Hz].
        calibration: the MVC calibration of the same armband.
        alignment: "centred" (offline, no lag: the RMS window centred on each sample) or "causal"
            (as a live stream sees it, half a window late).

    Returns:
        Shape (n,), sigma in [0, 1].
    """
    signal = np.asarray(signal, dtype=float)
    if signal.ndim != 2 or signal.shape[1] != calibration.channels:
        raise SignalError(
            f"the recording has {signal.shape[1] if signal.ndim == 2 else 1} channel(s) but the calibration "
            f"was made with {calibration.channels}; calibrate with the same armband"
        )
    env = envelope(signal, EmgChainConfig(rate_hz=rate_hz, mains_hz=calibration.mains_hz), alignment)
    return stiffness(env, calibration.e_max)
