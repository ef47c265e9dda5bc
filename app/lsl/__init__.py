"""Live sEMG over Lab Streaming Layer (LSL): discovery, a live stiffness inlet, outlets, guided MVC capture.

pylsl is reached only through :func:`app.lsl.scope.lsl`, which keeps discovery on this machine unless
:func:`set_scope` was called first with another scope. Nothing here imports a web or GUI framework.
"""

from app.lsl.capture import CapturePrompt, CaptureProtocol, MvcCapture
from app.lsl.checks import check_stream, pick_channels
from app.lsl.config import MIN_RATE_HZ, LiveConfig, parse_channels
from app.lsl.discovery import StreamDescription, StreamSelector, discover, resolve
from app.lsl.errors import StreamError, StreamFormatError, StreamLostError, StreamNotFoundError, StreamScopeError
from app.lsl.inlet import LiveSemg, StiffnessListener
from app.lsl.link import LiveLink
from app.lsl.outlet import (
    MAX_STREAM_RATE_HZ,
    STIFFNESS_RATE_HZ,
    STREAM_RATE,
    StiffnessOutlet,
    check_stream_rate,
    semg_outlet,
    stream_file,
)
from app.lsl.recording import PREROLL_S, take_semg
from app.lsl.ring import SampleRing, SemgSegment
from app.lsl.scope import SCOPES, applied_scope, lsl, set_scope
from app.lsl.status import Gap, LiveStatus

__all__ = [
    "MAX_STREAM_RATE_HZ",
    "MIN_RATE_HZ",
    "PREROLL_S",
    "SCOPES",
    "STIFFNESS_RATE_HZ",
    "STREAM_RATE",
    "CapturePrompt",
    "CaptureProtocol",
    "Gap",
    "LiveConfig",
    "LiveLink",
    "LiveSemg",
    "LiveStatus",
    "MvcCapture",
    "SampleRing",
    "SemgSegment",
    "StiffnessListener",
    "StiffnessOutlet",
    "StreamDescription",
    "StreamError",
    "StreamFormatError",
    "StreamLostError",
    "StreamNotFoundError",
    "StreamScopeError",
    "StreamSelector",
    "applied_scope",
    "check_stream",
    "check_stream_rate",
    "discover",
    "lsl",
    "parse_channels",
    "pick_channels",
    "resolve",
    "semg_outlet",
    "set_scope",
    "stream_file",
    "take_semg",
]
