"""ASGI middleware at the API's border: Host, Origin and Fetch Metadata checks, framing headers,
and the request size limit.

All are plain ASGI (not FastAPI's ``@middleware("http")``) so that they see every request before
any body is read, including chunked bodies that carry no Content-Length.
"""

from __future__ import annotations

import json

from app.security import PAGE_PORT, OriginPolicy

__all__ = ["API_PREFIX", "FRAME_HEADERS", "BodyLimit", "FrameGuard", "HostOriginGuard"]

_STATE_CHANGING = {"POST", "PUT", "PATCH", "DELETE"}
API_PREFIX = "/api/"
"""Every route under it, reads included, answers only the studio's own pages: its exports run the
inverse kinematics and the time laws (seconds of work, megabytes of answer), and no page of another
site has any use for the others (it could not read them: no CORS)."""

FRAME_HEADERS = [
    (b"content-security-policy", b"frame-ancestors 'self'"),
    (b"x-frame-options", b"SAMEORIGIN"),  # for browsers that do not know frame-ancestors
]
"""Only the studio's own pages may frame its pages (clickjacking: a site showing the studio in an
invisible frame over its own buttons)."""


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
    """Refuse requests not addressed to the studio (421), and state changes, websockets and reads of
    the API from other pages (403), by the policy's :meth:`~app.security.OriginPolicy.request_allowed`.

    A GET is refused too, not only a state change: an ``<img>`` on any site can send one (with
    ``Sec-Fetch-Site: cross-site`` and no ``Origin``), and an export costs the studio seconds of work.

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
            port = (scope.get("server") or ("", PAGE_PORT))[1]
            return await _send_json(
                send, 421, f"this studio answers only to its own address: open it at http://127.0.0.1:{port}/"
            )
        state_changing = scope["type"] == "websocket" or scope.get("method") in _STATE_CHANGING
        api_read = not state_changing and scope.get("path", "").startswith(API_PREFIX)
        if (state_changing or api_read) and not self.policy.request_allowed(
            _header(scope, b"sec-fetch-site"), _header(scope, b"origin")
        ):
            if scope["type"] == "websocket":
                return await send({"type": "websocket.close", "code": 1008})
            if api_read:
                return await _send_json(
                    send,
                    403,
                    "the studio's API answers only the studio's own page, not other web sites: open the studio "
                    "and download from there, or use a client that is not a browser (curl, a script)",
                )
            return await _send_json(send, 403, "requests from other web pages are refused; use the studio's own page")
        return await self.app(scope, receive, send)


class FrameGuard:
    """Add FRAME_HEADERS to every HTTP answer (the refusals of the other middleware included).

    Args:
        app: the ASGI application.
    """

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def framed_send(event):
            if event["type"] == "http.response.start":
                names = {name for name, _ in FRAME_HEADERS}
                headers = [(k, v) for k, v in event.get("headers", ()) if k.lower() not in names]
                event = event | {"headers": headers + FRAME_HEADERS}
            await send(event)

        await self.app(scope, receive, framed_send)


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
