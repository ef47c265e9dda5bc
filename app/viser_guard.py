"""The 3D scene's handshake, checked by the studio's Host/Origin policy.

viser serves its client and its websocket through ``websockets.asyncio.server.serve`` and checks
neither the Host nor the Origin of a connection, so any web page could drive the shared scene.
:func:`guarded_viser_server` starts the viser server with its ``process_request`` hook wrapped:
every HTTP request and websocket handshake whose Host or Origin the policy refuses is answered 403
before viser sees it.
"""

from __future__ import annotations

import contextlib
import http
import io
import threading
from contextlib import contextmanager

import websockets.asyncio.server
from websockets.datastructures import Headers
from websockets.http11 import Response

from app.security import OriginPolicy

__all__ = ["guarded_viser_server"]

_PATCH_LOCK = threading.Lock()


def _refusal(reason: str) -> Response:
    body = f"403 Forbidden: {reason}\n".encode()
    return Response(
        http.HTTPStatus.FORBIDDEN,
        "Forbidden",
        Headers({"Content-Type": "text/plain; charset=utf-8", "Content-Length": str(len(body))}),
        body,
    )


def _guard(policy: OriginPolicy, inner):
    def process_request(connection, request):
        hosts, origins = request.headers.get_all("Host"), request.headers.get_all("Origin")
        if len(hosts) != 1 or not policy.host_allowed(hosts[0]):
            return _refusal("this scene answers only to its own address")
        if len(origins) > 1 or not policy.origin_allowed(origins[0] if origins else None):
            return _refusal("connections from other web pages are refused")
        return inner(connection, request) if inner is not None else None

    return process_request


@contextmanager
def _guarded_serve(policy: OriginPolicy):
    original = websockets.asyncio.server.serve

    def serve(*args, **kwargs):
        kwargs["process_request"] = _guard(policy, kwargs.get("process_request"))
        return original(*args, **kwargs)

    with _PATCH_LOCK:
        websockets.asyncio.server.serve = serve
        try:
            yield
        finally:
            websockets.asyncio.server.serve = original


def guarded_viser_server(policy: OriginPolicy, **kwargs):
    """A started ``viser.ViserServer(**kwargs)`` whose HTTP and websocket handshakes obey the policy."""
    import viser

    # ViserServer binds its socket (calling serve) before its constructor returns; it prints its
    # own banner even when not verbose, which would give the user a second address to open.
    with _guarded_serve(policy), contextlib.redirect_stdout(io.StringIO()):
        return viser.ViserServer(**kwargs)
