"""Guided MVC calibration from a live stream (paper 000 Sec. II-A, Fig. 2).

The user rests, then stiffens the hand at maximum three times, prompted with a countdown. The
prompts follow the stream's own timestamps (not the wall clock), so what is prompted and what is
recorded cannot drift apart. The captured raw samples then go through exactly the calibration a
file gets (:func:`app.semg.calibrate`: contraction detection and eq. 2).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

from app.lsl.errors import StreamError
from app.lsl.inlet import LiveSemg
from app.lsl.ring import SemgSegment
from app.parameters import check_bounds, parameter
from app.semg import CalibrationResult, calibrate

__all__ = ["CapturePrompt", "CaptureProtocol", "MvcCapture"]


@dataclass(frozen=True)
class CaptureProtocol:
    """Timing of the guided capture.

    Attributes:
        contractions: how many maximum contractions (the paper asks for three).
        lead_in_s: rest before the first contraction, for the resting level [s].
        contract_s: each contraction [s] (the detection needs >= 0.5 s; 1-3 s is comfortable).
        relax_s: rest after each contraction [s].
        countdown_s: the last seconds of each rest are counted down [s].
        stall_s: the capture fails when no data arrives for this long [s].
    """

    contractions: int = parameter(3, "maximum contractions of the guided capture", low=1, high=10)
    lead_in_s: float = parameter(4.0, "rest before the first contraction", unit="s", low=0.0, low_open=True, high=60.0)
    contract_s: float = parameter(3.0, "each contraction", unit="s", low=0.5, high=30.0)
    relax_s: float = parameter(4.0, "rest after each contraction", unit="s", low=0.0, low_open=True, high=60.0)
    countdown_s: float = parameter(
        3.0, "the last seconds of each rest are counted down", unit="s", low=0.0, low_open=True, high=60.0
    )
    stall_s: float = parameter(
        2.0, "the capture fails when no data arrives for this long", unit="s", low=0.0, low_open=True, high=60.0
    )

    def __post_init__(self) -> None:
        check_bounds(self)  # NaN, inf, text and out-of-range values, each with the field's range
        object.__setattr__(self, "contractions", int(self.contractions))
        for name in ("lead_in_s", "contract_s", "relax_s", "countdown_s", "stall_s"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def total_s(self) -> float:
        """Length of the whole capture [s]."""
        return self.lead_in_s + self.contractions * (self.contract_s + self.relax_s)

    def _phases(self) -> list[tuple[float, float]]:
        """(start, end) of every phase [s]."""
        bounds = [0.0, self.lead_in_s]
        for _ in range(self.contractions):
            bounds += [bounds[-1] + self.contract_s, bounds[-1] + self.contract_s + self.relax_s]
        return list(zip(bounds[:-1], bounds[1:], strict=True))

    def prompt_times(self) -> list[float]:
        """When the prompt changes: each phase start and each second of its countdown, then the end [s]."""
        times = []
        for start, end in self._phases():
            times.append(start)
            whole = math.ceil(end - start - 1e-9)
            times += [end - k for k in range(whole - 1, 0, -1) if end - k > start + 1e-9]
        return times + [self.total_s]

    def prompt_at(self, elapsed_s: float) -> CapturePrompt:
        """What the user should be doing ``elapsed_s`` after the start."""
        total = self.total_s
        if elapsed_s >= total:
            return CapturePrompt("done", self.contractions, 0, total, total, "Done: computing the calibration")
        cycle = self.contract_s + self.relax_s
        if elapsed_s < self.lead_in_s:
            phase, index, left = "rest", 1, self.lead_in_s - elapsed_s
        else:
            k, into = divmod(elapsed_s - self.lead_in_s, cycle)
            index = int(k) + 1
            if into < self.contract_s:
                phase, left = "contract", self.contract_s - into
            else:
                phase, left, index = "rest", cycle - into, index + 1
        seconds = int(math.ceil(left - 1e-9))
        n = self.contractions
        if phase == "contract":
            message = f"Stiffen your hand as hard as you can ({index} of {n}): {seconds}"
        elif index > n:
            message = f"Relax ({seconds})"
        elif left <= self.countdown_s:
            message = f"Relax. Contraction {index} of {n} in {seconds}"
        else:
            message = "Relax your hand"
        return CapturePrompt(phase, min(index, n), seconds, float(elapsed_s), total, message)


@dataclass(frozen=True)
class CapturePrompt:
    """One prompt of the guided capture.

    Attributes:
        phase: ``rest``, ``contract`` or ``done``.
        contraction: the contraction (1-based) under way or coming next.
        seconds_left: whole seconds left in this phase (the countdown).
        elapsed_s: time since the start, on the stream's clock [s].
        total_s: length of the capture [s].
        message: the text to show.
    """

    phase: str
    contraction: int
    seconds_left: int
    elapsed_s: float
    total_s: float
    message: str

    def to_dict(self) -> dict:
        return {
            "phase": self.phase,
            "contraction": self.contraction,
            "seconds_left": self.seconds_left,
            "elapsed_s": self.elapsed_s,
            "total_s": self.total_s,
            "message": self.message,
        }


class MvcCapture:
    """A guided capture on a connected stream; :meth:`run` blocks, so GUIs call it in a thread.

    Args:
        live: the connected stream (no calibration needed).
        protocol: the timing.
        on_prompt: called with each new prompt (a change of phase or of the countdown second).
    """

    def __init__(
        self,
        live: LiveSemg,
        protocol: CaptureProtocol | None = None,
        on_prompt: Callable[[CapturePrompt], None] | None = None,
    ) -> None:
        self.live = live
        self.protocol = protocol or CaptureProtocol()
        self.on_prompt = on_prompt
        self._cancel = threading.Event()
        self._prompt: CapturePrompt | None = None
        self.segment: SemgSegment | None = None  # the raw samples used, once captured

    @property
    def prompt(self) -> CapturePrompt | None:
        """The newest prompt (None before the start)."""
        return self._prompt

    def cancel(self) -> None:
        """Stop :meth:`run` (it raises StreamError)."""
        self._cancel.set()

    def _show(self, prompt: CapturePrompt) -> None:
        old = self._prompt
        if old is None or (old.phase, old.contraction, old.seconds_left) != (
            prompt.phase,
            prompt.contraction,
            prompt.seconds_left,
        ):
            self._prompt = prompt
            if self.on_prompt is not None:
                self.on_prompt(prompt)

    def run(self) -> CalibrationResult:
        """Prompt the user through the protocol, then calibrate on the captured samples.

        Returns:
            The calibration (eq. 2) and the envelope sum for its plot, with times from the start.

        Raises:
            StreamError: the stream stalled or vanished for ``stall_s``, or the capture was cancelled.
            SignalError: the captured signal holds no contraction (the same checks as a file).
        """
        live, protocol = self.live, self.protocol
        start = live.status().t_last
        if start is None:
            if not live.wait_for(-math.inf, protocol.stall_s):
                raise StreamError(f"no data from stream {live.stream.name!r}: is the armband on and streaming?")
            start = live.span()[0]
        end = start + protocol.total_s
        # Every prompt is shown in order, even when data comes in bursts (a stall, a fast replay).
        for when in protocol.prompt_times():
            if self._cancel.is_set():
                raise StreamError("the calibration capture was cancelled")
            if not live.wait_for(start + when, protocol.stall_s):
                raise StreamError(
                    f"stream {live.stream.name!r} sent no data for {protocol.stall_s:g} s during the calibration "
                    f"({live.status().message or 'stalled'}); start the capture again"
                )
            self._show(protocol.prompt_at(when))
        segment = live.segment(start, end)
        self.segment = segment
        result = calibrate(segment.signal, live.rate_hz, live.config.mains_hz)
        gaps = [g for g in live.gaps() if start <= g.t_after <= end]
        if gaps:
            missing = sum(g.missing for g in gaps)
            result.warnings.append(f"the stream had {len(gaps)} gap(s) ({missing} samples missing) during the capture")
        return result
