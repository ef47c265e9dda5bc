"""Live LSL streams over HTTP: list them, connect one, see it, calibrate from it, disconnect.

Every route calls the studio's one live link (``studio.live``); the routes are plain ``def`` so
that discovery (which listens for a moment) runs in FastAPI's thread pool, never on the event loop.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from app.errors import InvalidParameterError
from app.lsl import CaptureProtocol, StreamNotFoundError, StreamSelector, parse_channels

__all__ = ["router"]

_SELECTOR_HELP = 'a selector: "type=EMG", "name=NAME", "source_id=ID", or {"type": ..., "name": ..., "source_id": ...}'


def _selector(value) -> StreamSelector:
    if isinstance(value, str):
        return StreamSelector.parse(value)
    if isinstance(value, dict):
        return StreamSelector.from_mapping(value)
    raise InvalidParameterError(f"selector must be {_SELECTOR_HELP}, got {value!r}")


def _channels(value) -> tuple[int, ...] | None:
    if value is None or isinstance(value, str):
        return parse_channels(value)
    if isinstance(value, list) and all(isinstance(c, int) and not isinstance(c, bool) for c in value):
        return parse_channels(",".join(str(c) for c in value)) if value else None
    raise InvalidParameterError(f"channels must be a list of channel numbers from 1 or text like '1-8', got {value!r}")


class StreamRequest(BaseModel):
    """Body of ``POST /api/stream``."""

    selector: str | dict[str, str] = Field("type=EMG", description=_SELECTOR_HELP)
    channels: list[int] | str | None = Field(None, description="channel numbers from 1, e.g. [1, 2, 3] or '1-8'")


class CaptureRequest(BaseModel):
    """Body of ``POST /api/stream/calibration`` (the guided MVC capture's timing)."""

    contractions: int = Field(3, ge=1, le=10)
    lead_in_s: float = Field(4.0, gt=0, le=60)
    contract_s: float = Field(3.0, ge=0.5, le=30)
    relax_s: float = Field(4.0, gt=0, le=60)


router = APIRouter(tags=["live sEMG (LSL)"])


@router.get("/api/streams")
async def list_streams(
    request: Request,
    type: Annotated[str, Query(description="stream type to list; * lists every type")] = "EMG",
    name: Annotated[str | None, Query()] = None,
    source_id: Annotated[str | None, Query()] = None,
    wait_s: Annotated[float, Query(gt=0, le=5, description="how long to listen for streams [s]")] = 1.0,
) -> list[dict]:
    """The LSL streams on the discovery scope (this machine unless the studio was started otherwise)."""
    fields = {"type": None if type in ("*", "") else type, "name": name, "source_id": source_id}
    selector = StreamSelector(**fields) if any(fields.values()) else None
    found = await run_in_threadpool(request.app.state.studio.live.streams, selector, wait_s)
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
    b = body or CaptureRequest()
    protocol = CaptureProtocol(b.contractions, b.lead_in_s, b.contract_s, b.relax_s)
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
