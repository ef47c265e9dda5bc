"""Server-sent events: the page hears of every change without reloading (docs/api.md).

``GET /api/events`` is an ``text/event-stream`` of events named ``recording``, ``deleted``,
``optimized``, ``calibration`` (data: ``{"recording_id": ...}``) and ``selection`` (data: the
selection; each stream sends the current one first, then every newer one in version order), with a
comment line every 15 s to keep the connection open.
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
    queue: asyncio.Queue[tuple[int | None, str]] = asyncio.Queue(QUEUE_LIMIT)  # (selection version, frame)

    def put(item: tuple[int | None, str]) -> None:
        if not queue.full():
            queue.put_nowait(item)

    def on_studio(event: str, recording_id: str | None) -> None:  # any thread
        loop.call_soon_threadsafe(put, (None, _frame(event, {"recording_id": recording_id})))

    def on_selection(selection) -> None:  # any thread; the selection calls its listeners in version order
        loop.call_soon_threadsafe(put, (selection.version, _frame("selection", selection.to_dict())))

    studio.listeners.append(on_studio)
    studio.selection.listeners.append(on_selection)

    async def stream():
        try:
            current = studio.selection.get()
            shown = current.version  # a change queued before this first frame is older: never sent after it
            yield _frame("selection", current.to_dict())
            while not await request.is_disconnected():
                try:
                    version, frame = await asyncio.wait_for(queue.get(), HEARTBEAT_S)
                except TimeoutError:
                    yield ": still here\n\n"
                    continue
                if version is not None:
                    if version <= shown:
                        continue
                    shown = version
                yield frame
        finally:
            studio.listeners.remove(on_studio)
            studio.selection.listeners.remove(on_selection)

    headers = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    return StreamingResponse(stream(), media_type="text/event-stream", headers=headers)
