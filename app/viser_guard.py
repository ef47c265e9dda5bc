"""The 3D scene's handshake, checked by the studio's Host/Origin policy.

viser serves its client and its websocket through ``websockets.asyncio.server.serve`` and checks
neither the Host nor the Origin of a connection, so any web page could drive the shared scene.
:func:`guarded_viser_server` starts the viser server with its ``process_request`` hook wrapped:
every HTTP request and websocket handshake whose Host or Origin the policy refuses is answered 403
before viser sees it, and its ``process_response`` hook adds the framing policy to every answer:
only the studio's page (the other port) may show the scene in a frame.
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

from app.security import SCENE_PORT, OriginPolicy

__all__ = ["frame_ancestors", "guarded_viser_server"]

_PATCH_LOCK = threading.Lock()


def _refusal(reason: str) -> Response:
    body = f"403 Forbidden: {reason}\n".encode()
    return Response(
        http.HTTPStatus.FORBIDDEN,
        "Forbidden",
        Headers({"Content-Type": "text/plain; charset=utf-8", "Content-Length": str(len(body))}),
        body,
    )


def frame_ancestors(policy: OriginPolicy, scene_port: int) -> str:
    """The scene's ``Content-Security-Policy``: the studio's page origins (its ports but the scene's) may
    frame it, and no one else.

    The page embeds the scene in an iframe, so the scene cannot answer ``X-Frame-Options: SAMEORIGIN``
    (the page is another origin: another port), and X-Frame-Options has no way to name another origin
    (``ALLOW-FROM`` is obsolete and ignored by current browsers). CSP ``frame-ancestors`` can, and every
    current browser honours it; a browser too old for it frames the scene as before.
    """
    return "frame-ancestors " + (" ".join(policy.page_origins(exclude_port=scene_port)) or "'none'")


def _framed(csp: str, inner):
    def process_response(connection, request, response):
        if inner is not None:
            response = inner(connection, request, response) or response
        if response is not None:
            if "Content-Security-Policy" in response.headers:
                del response.headers["Content-Security-Policy"]
            response.headers["Content-Security-Policy"] = csp
        return response

    return process_response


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
def _guarded_serve(policy: OriginPolicy, scene_port: int):
    original = websockets.asyncio.server.serve

    def serve(*args, **kwargs):
        port = args[2] if len(args) > 2 else kwargs.get("port", scene_port)  # the port viser tries now
        kwargs["process_request"] = _guard(policy, kwargs.get("process_request"))
        kwargs["process_response"] = _framed(frame_ancestors(policy, int(port)), kwargs.get("process_response"))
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
    with _guarded_serve(policy, int(kwargs.get("port", SCENE_PORT))), contextlib.redirect_stdout(io.StringIO()):
        return viser.ViserServer(**kwargs)
