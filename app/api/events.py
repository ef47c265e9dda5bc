"""Server-sent events: the page hears of every change without reloading (docs/api.md).

``GET /api/events`` is an ``text/event-stream`` of events named ``recording``, ``deleted``,
``optimized``, ``calibration`` (data: ``{"recording_id": ...}``) and ``selection`` (data: the
selection), with a comment line every 15 s to keep the connection open.
"""

from __future__ import annotations

import asyncio
import json

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse

__all__ = ["HEARTBEAT_S", "router"]

router = APIRouter(prefix="/api/events", tags=["events"])
HEARTBEAT_S = 15.0
QUEUE_LIMIT = 256  # a page that stops reading loses events rather than the studio's memory


def _frame(event: str, data: dict) -> str:
    return f"event: {event}\ndata: {json.dumps(data)}\n\n"


@router.get("")
async def events(request: Request) -> StreamingResponse:
    """The studio's changes as server-sent events."""
    studio = request.app.state.studio
    loop = asyncio.get_running_loop()
    queue: asyncio.Queue[str] = asyncio.Queue(QUEUE_LIMIT)

    def put(frame: str) -> None:
        if not queue.full():
            queue.put_nowait(frame)

    def on_studio(event: str, recording_id: str | None) -> None:  # any thread
        loop.call_soon_threadsafe(put, _frame(event, {"recording_id": recording_id}))

    def on_selection(selection) -> None:  # any thread
        loop.call_soon_threadsafe(put, _frame("selection", selection.to_dict()))

    studio.listeners.append(on_studio)
    studio.selection.listeners.append(on_selection)

    async def stream():
        try:
            yield _frame("selection", studio.selection.get().to_dict())
            while not await request.is_disconnected():
                try:
                    yield await asyncio.wait_for(queue.get(), HEARTBEAT_S)
                except TimeoutError:
                    yield ": still here\n\n"
        finally:
            studio.listeners.remove(on_studio)
            studio.selection.listeners.remove(on_selection)

    headers = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    return StreamingResponse(stream(), media_type="text/event-stream", headers=headers)
