"""sEMG processing, MVC calibration and hand stiffness (paper 000 Sec. II-A, IV-A)."""

from app.semg.calibration import Calibration, CalibrationResult, calibrate, stiffness, stiffness_at
from app.semg.filters import EmgChain, EmgChainConfig, envelope
from app.semg.synthetic import SyntheticSemg, calibration_recording, semg_for_stiffness

__all__ = [
    "Calibration",
    "CalibrationResult",
    "EmgChain",
    "EmgChainConfig",
    "SyntheticSemg",
    "calibrate",
    "calibration_recording",
    "envelope",
    "semg_for_stiffness",
    "stiffness",
    "stiffness_at",
    "stiffness_from_semg",
]


def stiffness_from_semg(signal, rate_hz: float, calibration: Calibration):
    """Stiffness sigma at every sEMG sample from a raw recording and a calibration (eq. 1).

    Args:
        signal: Shape (n, channels), raw sEMG.
        rate_hz: its rate [Hz].
        calibration: the MVC calibration of the same armband.

    Returns:
        Shape (n,), sigma in [0, 1].
    """
    import numpy as np

    from app.errors import SignalError

    signal = np.asarray(signal, dtype=float)
    if signal.ndim != 2 or signal.shape[1] != calibration.channels:
        raise SignalError(
            f"the recording has {signal.shape[1] if signal.ndim == 2 else 1} channel(s) but the calibration "
            f"was made with {calibration.channels}; calibrate with the same armband"
        )
    env = envelope(signal, EmgChainConfig(rate_hz=rate_hz, mains_hz=calibration.mains_hz))
    return stiffness(env, calibration.e_max)
