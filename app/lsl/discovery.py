"""Finding LSL streams on the discovery scope and describing them.

A selector names the stream to use: ``type=EMG``, ``name=MyoArmband``, ``source_id=trigno-1``, or
several of them joined by commas (all must match), e.g. ``type=EMG,name=Trigno``.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.errors import InvalidParameterError
from app.lsl.errors import StreamNotFoundError
from app.lsl.scope import lsl

__all__ = ["StreamDescription", "StreamSelector", "describe", "discover", "resolve"]

_KEYS = ("type", "name", "source_id")
_FORMATS = {1: "float32", 2: "double64", 3: "string", 4: "int32", 5: "int16", 6: "int8", 7: "int64", 0: "undefined"}


@dataclass(frozen=True)
class StreamSelector:
    """Which stream to use; every field given must match exactly.

    Attributes:
        type: the stream's content type (``EMG`` for sEMG armbands).
        name: the stream's name.
        source_id: the stream's source id (stable across restarts of a device).
    """

    type: str | None = None
    name: str | None = None
    source_id: str | None = None

    def __post_init__(self) -> None:
        if self.type is None and self.name is None and self.source_id is None:
            raise InvalidParameterError("a stream selector needs type=..., name=... or source_id=...")

    @classmethod
    def parse(cls, text: str) -> StreamSelector:
        """A selector from ``key=value[,key=value...]`` text, keys among type, name, source_id."""
        fields: dict[str, str] = {}
        for part in str(text).split(","):
            key, sep, value = part.partition("=")
            key, value = key.strip(), value.strip()
            if not sep or key not in _KEYS or not value:
                raise InvalidParameterError(
                    f"cannot read the stream selector {str(text)[:60]!r}; write type=EMG, name=NAME or source_id=ID "
                    "(several joined by commas)"
                )
            if key in fields:
                raise InvalidParameterError(f"the stream selector {str(text)[:60]!r} gives {key} twice")
            fields[key] = value
        return cls(**fields)

    @classmethod
    def from_mapping(cls, data: dict) -> StreamSelector:
        """A selector from a JSON object with some of the keys type, name, source_id."""
        if not isinstance(data, dict):
            raise InvalidParameterError("a stream selector is an object with type, name or source_id")
        unknown = sorted(set(data) - set(_KEYS))
        if unknown:
            raise InvalidParameterError(
                f"unknown selector key(s) {', '.join(str(k)[:20] for k in unknown[:5])}; "
                f"valid keys are {', '.join(_KEYS)}"
            )
        return cls(**{k: str(v) for k, v in data.items() if v not in (None, "")})

    def matches(self, stream: StreamDescription) -> bool:
        """Whether a stream has every field this selector gives."""
        return all(getattr(self, key) in (None, getattr(stream, key)) for key in _KEYS)

    def xpath(self) -> str | None:
        """The selector as an LSL resolve predicate, None when a value holds a quote (XPath 1.0 cannot escape it)."""
        values = {key: getattr(self, key) for key in _KEYS if getattr(self, key) is not None}
        if any("'" in value for value in values.values()):
            return None
        return " and ".join(f"{key}='{value}'" for key, value in values.items())

    def __str__(self) -> str:
        return ",".join(f"{key}={getattr(self, key)}" for key in _KEYS if getattr(self, key) is not None)


@dataclass(frozen=True)
class StreamDescription:
    """What a stream says about itself.

    Attributes:
        name: the stream's name.
        type: its content type (``EMG``, ``EEG``, ``Markers``, ...).
        channels: number of channels.
        rate_hz: nominal sampling rate [Hz]; 0 for an irregular-rate stream.
        channel_format: ``float32``, ``double64``, ``int16``, ``int32``, ``int8``, ``int64`` or ``string``.
        source_id: the source id ('' when the device sets none).
        hostname: the machine the outlet runs on.
        uid: the unique id of this outlet instance.
    """

    name: str
    type: str
    channels: int
    rate_hz: float
    channel_format: str
    source_id: str
    hostname: str
    uid: str

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.type,
            "channels": self.channels,
            "rate_hz": self.rate_hz,
            "channel_format": self.channel_format,
            "source_id": self.source_id,
            "hostname": self.hostname,
            "uid": self.uid,
        }

    def label(self) -> str:
        """One line for a list: name, type, channels, rate."""
        rate = "irregular rate" if self.rate_hz == 0 else f"{self.rate_hz:g} Hz"
        return f"{self.name} ({self.type}, {self.channels} ch, {rate}, {self.channel_format})"


def describe(info) -> StreamDescription:
    """The description of a ``pylsl.StreamInfo``."""
    return StreamDescription(
        name=info.name(),
        type=info.type(),
        channels=int(info.channel_count()),
        rate_hz=float(info.nominal_srate()),
        channel_format=_FORMATS.get(int(info.channel_format()), "undefined"),
        source_id=info.source_id(),
        hostname=info.hostname(),
        uid=info.uid(),
    )


def _resolved(wait_s: float) -> list:
    return list(lsl().resolve_streams(wait_time=float(wait_s)))


def discover(selector: StreamSelector | None = None, wait_s: float = 1.0) -> list[StreamDescription]:
    """The streams on the discovery scope (this machine by default), optionally only matching ones.

    Args:
        selector: keep only the streams it matches; all streams when None.
        wait_s: how long to listen for answers [s] (LSL needs a few hundred ms).
    """
    found = [describe(info) for info in _resolved(wait_s)]
    found = [d for d in found if selector is None or selector.matches(d)]
    return sorted(found, key=lambda d: (d.type, d.name, d.source_id, d.uid))


def resolve(selector: StreamSelector, wait_s: float = 1.0, uid: str | None = None):
    """The ``pylsl.StreamInfo`` and description of the first stream the selector matches.

    Args:
        selector: which stream.
        wait_s: how long to listen for answers [s].
        uid: prefer the stream instance with this uid (the one connected before).

    Raises:
        StreamNotFoundError: no stream matches; the message lists the streams that were seen.
    """
    predicate = selector.xpath()
    if predicate is not None and uid is None:  # returns as soon as a stream answers
        infos = list(lsl().resolve_bypred(predicate, 1, float(wait_s)))
    else:
        infos = _resolved(wait_s)
    pairs = [(info, describe(info)) for info in infos]
    matching = [(info, d) for info, d in pairs if selector.matches(d)]
    if not matching:
        if predicate is not None:
            pairs = [(info, describe(info)) for info in _resolved(min(wait_s, 0.5))]
        seen = "; ".join(d.label() for _, d in pairs) or "none"
        raise StreamNotFoundError(
            f"no LSL stream matches {selector} on the discovery scope (streams seen: {seen}); "
            "start the device's LSL app (or `python -m app semg-stream FILE.csv`), or change the selector"
        )
    matching.sort(key=lambda pair: (pair[1].uid != uid, pair[1].name, pair[1].source_id, pair[1].uid))
    return matching[0]
