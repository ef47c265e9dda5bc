"""ASGI middleware at the API's border: Host and Origin checks, and the request size limit.

Both are plain ASGI (not FastAPI's ``@middleware("http")``) so that they see every request before
any body is read, including chunked bodies that carry no Content-Length.
"""

from __future__ import annotations

import json

from app.security import OriginPolicy

__all__ = ["BodyLimit", "HostOriginGuard"]

_STATE_CHANGING = {"POST", "PUT", "PATCH", "DELETE"}


async def _send_json(send, status: int, detail: str, headers: list | None = None) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
            + (headers or []),
        }
    )
    await send({"type": "http.response.body", "body": body})


def _header(scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return value.decode("latin-1")
    return None


class HostOriginGuard:
    """Refuse requests not addressed to the studio (421) and state changes from other pages (403).

    Args:
        app: the ASGI application.
        policy: the studio's names and ports, or None to check nothing (tests of other parts).
    """

    def __init__(self, app, policy: OriginPolicy | None) -> None:
        self.app, self.policy = app, policy

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket") or self.policy is None:
            return await self.app(scope, receive, send)
        if not self.policy.host_allowed(_header(scope, b"host")):
            if scope["type"] == "websocket":
                return await send({"type": "websocket.close", "code": 1008})
            port = (scope.get("server") or ("", 8000))[1]
            return await _send_json(
                send, 421, f"this studio answers only to its own address: open it at http://127.0.0.1:{port}/"
            )
        state_changing = scope["type"] == "websocket" or scope.get("method") in _STATE_CHANGING
        if state_changing and not self.policy.origin_allowed(_header(scope, b"origin")):
            if scope["type"] == "websocket":
                return await send({"type": "websocket.close", "code": 1008})
            return await _send_json(send, 403, "requests from other web pages are refused; use the studio's own page")
        return await self.app(scope, receive, send)


class BodyLimit:
    """Answer 413 as soon as a request body passes max_bytes, with or without Content-Length.

    Args:
        app: the ASGI application.
        max_bytes: the largest body accepted.
    """

    def __init__(self, app, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        message = f"request larger than {self.max_bytes // 2**20} MB; uploads are limited to that size"
        length = _header(scope, b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            return await _send_json(send, 413, message)
        received = 0
        overflow = False
        answered = False

        async def limited_receive():
            nonlocal received, overflow
            event = await receive()
            if event["type"] == "http.request":
                received += len(event.get("body", b""))
                if received > self.max_bytes:
                    overflow = True
                    raise _BodyTooLargeError  # aborts the handler: nothing truncated is ever processed
            return event

        async def guarded_send(event):
            nonlocal answered
            if overflow:  # whatever the app answers to the aborted body, the caller learns why: 413
                if not answered:
                    answered = True
                    await _send_json(send, 413, message)
                return
            answered = answered or event["type"] == "http.response.start"
            await send(event)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except _BodyTooLargeError:
            pass
        if overflow and not answered:
            await _send_json(send, 413, message)


class _BodyTooLargeError(Exception):
    pass
