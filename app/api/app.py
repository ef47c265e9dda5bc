"""The FastAPI application of the studio (docs/api.md), calling the same Studio as the GUI.

Errors are JSON {"detail": "..."}: 403 refused (another web page, a bundled sample), 404 unknown id,
413 upload too large, 421 wrong Host, 422 invalid parameters or unreadable file, 503 busy (with
Retry-After) or recordings folder not writable, 507 disk full. The project's own exceptions carry
messages meant for the user; anything else is a bug and surfaces as a 500.

Nothing slow runs on the event loop: parsing, optimizing and exporting run in worker threads, so
``/api/health`` and the page answer while they work.
"""

from __future__ import annotations

import html
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from app.api import calibration, events, recordings, selection, streams, trajectories
from app.api.guard import BodyLimit, FrameGuard, HostOriginGuard
from app.api.uploads import MAX_UPLOAD_BYTES, UploadTooLargeError
from app.errors import BusyError, StorageError, TeachingError
from app.guide import guide
from app.parameters import describe
from app.recordings import NotFoundError, ReadOnlyError
from app.robot import TIME_LAWS, ExportConfig
from app.security import OriginPolicy
from app.splines import MAX_RATE_HZ, OptimizationConfig
from app.studio import Studio

__all__ = ["ROUTERS", "api_index", "create_app"]

STATIC = Path(__file__).resolve().parents[2] / "static"
ROUTERS = (recordings.router, trajectories.router, calibration.router, streams.router, selection.router, events.router)


def _validation_message(error: RequestValidationError) -> str:
    parts = []
    for item in error.errors():
        if item.get("type") == "json_invalid":
            parts.append(f"the request body is not valid JSON ({item.get('ctx', {}).get('error', 'unreadable')})")
            continue
        cause = item.get("ctx", {}).get("error")
        if isinstance(cause, TeachingError):  # a declared parameter's own check: its message names the field
            parts.append(str(cause))
            continue
        where = ".".join(str(p) for p in item.get("loc", []) if p not in ("body", "query", "path"))
        parts.append(f"{where or 'request'}: {item.get('msg', 'invalid')}")
    return "; ".join(parts) or "invalid request"


def api_index(schema: dict) -> str:
    """The /docs page: every route of the OpenAPI schema with its summary, self-contained (works offline)."""
    rows = []
    for path, operations in schema.get("paths", {}).items():
        for method, operation in operations.items():
            summary = (operation.get("description") or operation.get("summary", "")).split("\n\n")[0]
            rows.append(
                f"<tr><td><code>{method.upper()}</code></td><td><code>{html.escape(path)}</code></td>"
                f"<td>{html.escape(summary)}</td></tr>"
            )
    title = html.escape(schema.get("info", {}).get("title", "API"))
    return (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
        "<style>body{font:15px/1.4 sans-serif;margin:2em;max-width:60em}td{padding:2px 12px 2px 0}</style>"
        f"</head><body><h1>{title}</h1><p>The request and response formats, with every field's range, are in the "
        'OpenAPI schema <a href="/openapi.json">/openapi.json</a> (for any OpenAPI viewer or client generator) '
        "and described in the project's <code>docs/api.md</code>. The interactive Swagger page is not served: it "
        f"loads its scripts from the internet.</p><table>{''.join(rows)}</table></body></html>"
    )


def _detail(status: int, error: Exception, headers: dict | None = None) -> JSONResponse:
    return JSONResponse({"detail": str(error)}, status_code=status, headers=headers)


def create_app(studio: Studio, viser_url: str = "", scene_state=None, policy: OriginPolicy | None = None) -> FastAPI:
    """The FastAPI application of the studio.

    Args:
        studio: the shared state.
        viser_url: where the page finds the 3D scene.
        scene_state: a callable returning what the 3D scene shows (GET /api/scene), if a GUI runs.
        policy: the Host/Origin policy; None checks neither (an app under test without a server).
    """
    # FastAPI's Swagger UI and ReDoc pages load their scripts from a CDN, which an offline machine cannot
    # reach: both are off, and /docs is a plain page of our own (api_index) over /openapi.json.
    app = FastAPI(
        title="Teaching studio API",
        description="Programming by demonstration with an sEMG accuracy channel (docs/api.md).",
        version="0.2.0",
        docs_url=None,
        redoc_url=None,
    )
    app.state.studio = studio
    for router in ROUTERS:
        app.include_router(router)

    handlers = {
        NotFoundError: lambda e: _detail(404, e),
        ReadOnlyError: lambda e: _detail(403, e),
        UploadTooLargeError: lambda e: _detail(413, e),
        BusyError: lambda e: _detail(503, e, {"Retry-After": str(max(1, round(e.retry_after_s)))}),
        StorageError: lambda e: _detail(507 if e.full else 503, e),
        TeachingError: lambda e: _detail(422, e),
    }
    for kind, make in handlers.items():

        async def handle(_: Request, error: Exception, make=make):
            return make(error)

        app.add_exception_handler(kind, handle)

    @app.exception_handler(RequestValidationError)
    async def bad_request(_: Request, error: RequestValidationError):
        return JSONResponse({"detail": _validation_message(error)}, status_code=422)

    @app.get("/api/health")
    async def health() -> dict:
        return {"status": "ok"}

    @app.get("/api/config")
    async def config() -> dict:
        """Where the scene is, the upload limit, and every optimization parameter with its default and range."""
        return {
            "viser_url": viser_url,
            "max_upload_bytes": MAX_UPLOAD_BYTES,
            "max_rate_hz": MAX_RATE_HZ,
            "parameters": describe(OptimizationConfig),
            "export_parameters": describe(ExportConfig),
            "time_laws": list(TIME_LAWS),
            "guide": guide(),  # the first-run guide, the same text as the 3D panel's Help
        }

    @app.get("/api/scene")
    async def scene() -> dict:
        if scene_state is None:
            raise NotFoundError("no 3D scene runs in this server")
        return scene_state()

    @app.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return HTMLResponse(api_index(app.openapi()))

    @app.get("/", include_in_schema=False)
    async def index() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.add_middleware(BodyLimit, max_bytes=MAX_UPLOAD_BYTES + 65536)
    app.add_middleware(HostOriginGuard, policy=policy)
    app.add_middleware(FrameGuard)  # added last: runs first, so that every answer carries its headers
    return app
