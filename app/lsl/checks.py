"""Which streams can carry sEMG, and which of their channels to use; messages say what would work."""

from __future__ import annotations

from app.lsl.config import LiveConfig
from app.lsl.discovery import StreamDescription, StreamSelector
from app.lsl.errors import StreamFormatError
from app.semg import Calibration
from app.semg.filters import MAX_SEMG_RATE_HZ

__all__ = ["check_stream", "pick_channels"]

_TEXT_FORMATS = ("string", "undefined")


def pick_channels(stream: StreamDescription, config: LiveConfig, calibration: Calibration | None) -> tuple[int, ...]:
    """The 0-based channel indices to use, after checking the stream can carry them."""
    if config.channels is None:
        if calibration is not None and calibration.channels > stream.channels:
            raise StreamFormatError(
                f"stream {stream.name!r} has too few channels: {stream.channels}, where the calibration "
                f"needs {calibration.channels}; connect the armband it was made with or calibrate again"
            )
        if calibration is not None and calibration.channels < stream.channels:
            raise StreamFormatError(
                f"stream {stream.name!r} has {stream.channels} channels and the calibration {calibration.channels}: "
                f"pick {calibration.channels} of them (channels 1..{stream.channels})"
            )
        return tuple(range(stream.channels))
    beyond = [c for c in config.channels if c > stream.channels]
    if beyond:
        raise StreamFormatError(
            f"stream {stream.name!r} has too few channels for channel(s) {beyond}: it has {stream.channels} "
            f"(valid channel numbers are 1..{stream.channels})"
        )
    if calibration is not None and calibration.channels != len(config.channels):
        raise StreamFormatError(
            f"{len(config.channels)} channel(s) are picked but the calibration was made with "
            f"{calibration.channels}; pick {calibration.channels} channels or calibrate with these"
        )
    return tuple(c - 1 for c in config.channels)


def check_stream(stream: StreamDescription, selector: StreamSelector, config: LiveConfig) -> None:
    """Refuse streams that cannot carry sEMG, with a message that says what would work.

    Raises:
        StreamFormatError: text samples, a type other than the selector's (``EMG`` by default) or a
            nominal rate below ``config.min_rate_hz`` or above MAX_SEMG_RATE_HZ.
    """
    if stream.channel_format in _TEXT_FORMATS:
        raise StreamFormatError(
            f"stream {stream.name!r} (type {stream.type}) carries {stream.channel_format} samples, not numbers; "
            "an sEMG stream has float or integer samples"
        )
    wanted = selector.type or "EMG"
    if stream.type.lower() != wanted.lower():
        raise StreamFormatError(
            f"stream {stream.name!r} has the wrong type {stream.type!r}, not {wanted}; if it really carries sEMG "
            f"select it with type={stream.type},name={stream.name}"
        )
    if 0 < stream.rate_hz < config.min_rate_hz:
        raise StreamFormatError(
            f"stream {stream.name!r} runs at {stream.rate_hz:g} Hz, below the {config.min_rate_hz:g} Hz the sEMG "
            "chain needs (1000 Hz is usual); raise the device's sampling rate"
        )
    if stream.rate_hz > MAX_SEMG_RATE_HZ:
        raise StreamFormatError(
            f"stream {stream.name!r} says it runs at {stream.rate_hz:g} Hz, above the {MAX_SEMG_RATE_HZ:g} Hz an "
            "sEMG rate may have; set the device's nominal rate"
        )
