"""sEMG processing, MVC calibration and hand stiffness (paper 000 Sec. II-A, IV-A)."""

from app.semg.calibration import Calibration, CalibrationResult, calibrate, stiffness, stiffness_at
from app.semg.filters import EmgChain, EmgChainConfig, envelope
from app.semg.join import SemgRecording, semg_stiffness_for_demonstration
from app.semg.estimate import stiffness_from_semg
from app.semg.synthetic import SyntheticSemg, calibration_recording, semg_for_stiffness

__all__ = [
    "Calibration",
    "CalibrationResult",
    "EmgChain",
    "EmgChainConfig",
    "SemgRecording",
    "SyntheticSemg",
    "calibrate",
    "calibration_recording",
    "envelope",
    "semg_for_stiffness",
    "semg_stiffness_for_demonstration",
    "stiffness",
    "stiffness_at",
    "stiffness_from_semg",
]
