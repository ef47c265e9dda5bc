"""Live LSL streams over HTTP: list them, connect one, see it, calibrate from it, disconnect.

Every route calls the studio's one live link (``studio.live``); the routes are plain ``def`` so
that discovery (which listens for a moment) runs in FastAPI's thread pool, never on the event loop.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from app.api.schema import checked_number, request_model
from app.errors import InvalidParameterError
from app.lsl import CaptureProtocol, StreamNotFoundError, StreamSelector, parse_channels
from app.parameters import ParameterSpec
from app.semg.calibration import MAX_CHANNELS

__all__ = ["router"]

_SELECTOR_HELP = 'a selector: "type=EMG", "name=NAME", "source_id=ID", or {"type": ..., "name": ..., "source_id": ...}'


def _selector(value) -> StreamSelector:
    if isinstance(value, str):
        return StreamSelector.parse(value)
    if isinstance(value, dict):
        return StreamSelector.from_mapping(value)
    raise InvalidParameterError(f"selector must be {_SELECTOR_HELP}, got a {type(value).__name__}")


_CHANNELS_HELP = f"channels must be a list of channel numbers from 1 to {MAX_CHANNELS}, or text like '1-8'"


def _channels(value) -> tuple[int, ...] | None:
    """The channel picks of a request, refused by count before anything is expanded (messages never echo it)."""
    if value is None or isinstance(value, str):
        return parse_channels(value)
    if not isinstance(value, list):
        raise InvalidParameterError(f"{_CHANNELS_HELP}, got a {type(value).__name__}")
    if len(value) > MAX_CHANNELS:
        raise InvalidParameterError(f"{_CHANNELS_HELP}: the list has {len(value)} entries")
    if not all(isinstance(c, int) and not isinstance(c, bool) for c in value):
        bad = next(c for c in value if not isinstance(c, int) or isinstance(c, bool))
        raise InvalidParameterError(f"{_CHANNELS_HELP}, got an entry {str(bad)[:20]!r}")
    return parse_channels(",".join(str(c) for c in value)) if value else None


class StreamRequest(BaseModel):
    """Body of ``POST /api/stream``."""

    selector: Annotated[str, Field(max_length=600)] | dict[str, Annotated[str, Field(max_length=200)]] = Field(
        "type=EMG", description=_SELECTOR_HELP
    )
    channels: Any = Field(
        None,
        description=f"channel numbers from 1 to {MAX_CHANNELS}, e.g. [1, 2, 3] or '1-8' (at most {MAX_CHANNELS})",
        json_schema_extra={"anyOf": [{"type": "array", "items": {"type": "integer"}}, {"type": "string"}]},
    )


CaptureRequest = request_model("CaptureRequest", CaptureProtocol)
"""Body of ``POST /api/stream/calibration`` (the guided MVC capture's timing): every field optional,
checked by CaptureProtocol's declared ranges (NaN and text get the field's own message)."""

WAIT = ParameterSpec(name="wait_s", default=1.0, help="how long to listen for streams", unit="s", low=0.0,
                     low_open=True, high=5.0)  # fmt: skip


router = APIRouter(tags=["live sEMG (LSL)"])


@router.get("/api/streams")
async def list_streams(
    request: Request,
    type: Annotated[str, Query(max_length=200, description="stream type to list; * lists every type")] = "EMG",
    name: Annotated[str | None, Query(max_length=200)] = None,
    source_id: Annotated[str | None, Query(max_length=200)] = None,
    wait_s: Annotated[checked_number(WAIT, "default 1 s"), Query()] = None,
) -> list[dict]:
    """The LSL streams on the discovery scope (this machine unless the studio was started otherwise).

    At most a few discoveries run at once (each listens for ``wait_s``); more are answered 503 with Retry-After."""
    fields = {"type": None if type in ("*", "") else type, "name": name, "source_id": source_id}
    selector = StreamSelector(**fields) if any(fields.values()) else None
    wait = WAIT.default if wait_s is None else wait_s
    found = await run_in_threadpool(request.app.state.studio.live.streams, selector, wait)
    return [d.to_dict() for d in found]


@router.get("/api/stream")
async def get_stream(request: Request) -> dict:
    """The connected stream's state (``connected: false`` when none), with the calibration capture."""
    live = request.app.state.studio.live
    return {**live.status(), "capture": live.capture_status()}


@router.post("/api/stream")
async def connect_stream(request: Request, body: StreamRequest | None = None) -> dict:
    """Connect a stream (replacing the connected one) with the current calibration."""
    studio = request.app.state.studio
    body = body or StreamRequest()
    selector, channels = _selector(body.selector), _channels(body.channels)
    try:
        return await run_in_threadpool(studio.live.connect, selector, channels)
    except StreamNotFoundError as error:
        raise HTTPException(status_code=404, detail=str(error)) from None


@router.delete("/api/stream")
async def disconnect_stream(request: Request) -> dict:
    """Disconnect the stream; ``disconnected`` says whether one was connected."""
    was = await run_in_threadpool(request.app.state.studio.live.disconnect)
    return {"connected": False, "disconnected": was}


@router.post("/api/stream/calibration")
async def start_calibration(request: Request, body: CaptureRequest | None = None) -> dict:
    """Start the guided MVC capture on the connected stream; poll ``GET /api/stream/calibration``.

    When it is done its calibration is the studio's current calibration (``GET /api/calibration``).
    """
    values = {k: v for k, v in (body.config_values() if body is not None else {}).items() if v is not None}
    protocol = CaptureProtocol(**values)
    return request.app.state.studio.live.start_capture(protocol)


@router.get("/api/stream/calibration")
async def calibration_status(request: Request) -> dict:
    """The capture's state (idle, running, done, failed), its current prompt, and its result."""
    return request.app.state.studio.live.capture_status()


@router.delete("/api/stream/calibration")
async def cancel_calibration(request: Request) -> dict:
    """Cancel a running capture."""
    live = request.app.state.studio.live
    live.cancel_capture()
    return live.capture_status()
