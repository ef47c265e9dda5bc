"""The take recorder: samples the tool at exactly a fixed rate of simulated time.

Sample k of a take is taken at the first physics step at or after ``start + k / rate`` of
simulated time and stamped ``t_k = t_start + k / rate``, where ``t_start`` is read from the LSL
clock (``pylsl.local_clock``) when pylsl is installed, else from ``time.monotonic``. The stamps are
therefore exactly 1 / rate apart whatever the server's uptime, and live sEMG stamped on the LSL
clock lines up with them.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from app.demonstration import DEMONSTRATION_RATE_HZ
from app.errors import InvalidParameterError
from app.splines import Demonstration

__all__ = ["TakeRecorder", "take_clock"]


def take_clock() -> Callable[[], float]:
    """The clock that stamps the start of a take: LSL's ``local_clock`` if pylsl imports [s]."""
    try:
        from pylsl import local_clock
    except ImportError:  # pylsl is optional for teaching without an armband
        return time.monotonic
    return local_clock


class TakeRecorder:
    """Records one take: tool position, orientation and stiffness at ``rate_hz`` of simulated time.

    Args:
        rate_hz: the demonstration rate [Hz] (paper 000: 100 Hz).
        clock: the clock read once at the start of a take [s] (default: :func:`take_clock`).
    """

    def __init__(self, rate_hz: float = DEMONSTRATION_RATE_HZ, clock: Callable[[], float] | None = None) -> None:
        if not np.isfinite(rate_hz) or rate_hz <= 0:
            raise InvalidParameterError(f"the recording rate must be a finite number > 0 Hz, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self._clock = clock or take_clock()
        self.t_start: float | None = None
        self.sim_start = 0.0  # simulated time of the take's start and stop [s] (None while it runs)
        self.sim_stop: float | None = None
        self.clear()

    def clear(self) -> None:
        """Forget the take (and stop recording)."""
        self.position: list[np.ndarray] = []
        self.quaternion: list[np.ndarray] = []
        self.stiffness: list[float] = []
        self.active = False
        self.sim_stop = None

    def start(self, sim_time: float) -> None:
        """Begin a new take at simulated time ``sim_time`` [s]; the previous take is forgotten."""
        self.clear()
        self.active = True
        self.sim_start = float(sim_time)
        self.t_start = float(self._clock())

    def stop(self, sim_time: float) -> None:
        """Stop sampling at simulated time ``sim_time`` [s]; the take is kept until saved, discarded or a
        new take starts. It holds one sample at each ``1 / rate_hz`` from ``sim_start`` to ``sim_stop``."""
        if self.active:
            self.sim_stop = float(sim_time)
        self.active = False

    @property
    def count(self) -> int:
        """Samples in the take."""
        return len(self.position)

    @property
    def elapsed(self) -> float:
        """Duration of the take so far [s] (last stamp minus first)."""
        return max(self.count - 1, 0) / self.rate_hz

    @property
    def t(self) -> np.ndarray:
        """Shape (count,), the stamps t_start + k / rate [s]."""
        return (self.t_start or 0.0) + np.arange(self.count) / self.rate_hz

    def due(self, sim_time: float) -> bool:
        """Whether the next sample is due at simulated time ``sim_time`` [s]."""
        return self.active and sim_time + 1e-9 >= self.sim_start + self.count / self.rate_hz

    def add(self, position: np.ndarray, rotation: np.ndarray, stiffness: float) -> None:
        """Append sample k = count: position Shape (3,) [m], rotation Shape (3, 3), stiffness in [0, 1]."""
        xyzw = Rotation.from_matrix(rotation).as_quat()
        self.position.append(np.array(position, dtype=float))
        self.quaternion.append(xyzw[[3, 0, 1, 2]])
        self.stiffness.append(float(stiffness))

    def demonstration(self, with_orientation: bool, on_clock: bool = False) -> Demonstration:
        """The take as a demonstration: times from 0, or on the take's clock (``on_clock``, for live sEMG)."""
        return Demonstration(
            self.t if on_clock else np.arange(self.count) / self.rate_hz,
            np.array(self.position),
            np.array(self.quaternion) if with_orientation else None,
            stiffness=np.array(self.stiffness),
        )
