"""Live LSL streams over HTTP: list them, connect one, see it, calibrate from it, disconnect.

Every route calls the studio's one live link (``studio.live``); the routes are plain ``def`` so
that discovery (which listens for a moment) runs in FastAPI's thread pool, never on the event loop.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, Field

from app.errors import InvalidParameterError
from app.lsl import CaptureProtocol, StreamNotFoundError, StreamSelector, parse_channels

__all__ = ["streams_router"]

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


def streams_router(studio) -> APIRouter:
    """The routes of the live stream, bound to one studio."""
    router = APIRouter(tags=["live sEMG (LSL)"])

    @router.get("/api/streams")
    def list_streams(
        type: Annotated[str, Query(description="stream type to list; * lists every type")] = "EMG",
        name: Annotated[str | None, Query()] = None,
        source_id: Annotated[str | None, Query()] = None,
        wait_s: Annotated[float, Query(gt=0, le=5, description="how long to listen for streams [s]")] = 1.0,
    ) -> list[dict]:
        """The LSL streams on the discovery scope (this machine unless the studio was started otherwise)."""
        fields = {"type": None if type in ("*", "") else type, "name": name, "source_id": source_id}
        selector = StreamSelector(**fields) if any(fields.values()) else None
        return [d.to_dict() for d in studio.live.streams(selector, wait_s)]

    @router.get("/api/stream")
    def get_stream() -> dict:
        """The connected stream's state (``connected: false`` when none), with the calibration capture."""
        return {**studio.live.status(), "capture": studio.live.capture_status()}

    @router.post("/api/stream")
    def connect_stream(request: StreamRequest | None = None) -> dict:
        """Connect a stream (replacing the connected one) with the current calibration."""
        request = request or StreamRequest()
        try:
            return studio.live.connect(_selector(request.selector), studio.calibration, _channels(request.channels))
        except StreamNotFoundError as error:
            raise HTTPException(status_code=404, detail=str(error)) from None

    @router.delete("/api/stream")
    def disconnect_stream() -> dict:
        """Disconnect the stream; ``disconnected`` says whether one was connected."""
        return {"connected": False, "disconnected": studio.live.disconnect()}

    @router.post("/api/stream/calibration")
    def start_calibration(request: CaptureRequest | None = None) -> dict:
        """Start the guided MVC capture on the connected stream; poll ``GET /api/stream/calibration``."""
        r = request or CaptureRequest()
        return studio.live.start_capture(CaptureProtocol(r.contractions, r.lead_in_s, r.contract_s, r.relax_s))

    @router.get("/api/stream/calibration")
    def calibration_status() -> dict:
        """The capture's state (idle, running, done, failed), its current prompt, and its result."""
        return studio.live.capture_status()

    @router.delete("/api/stream/calibration")
    def cancel_calibration() -> dict:
        """Cancel a running capture."""
        studio.live.cancel_capture()
        return studio.live.capture_status()

    return router
