"""The HTTP API of shared/CONTRACT.md, on FastAPI, calling the same Studio as the GUI.

Errors are JSON {"detail": "..."}: 404 unknown id, 413 upload too large, 422 invalid parameters or
unreadable file. The project's own exceptions carry messages meant for the user; anything else is
a bug and surfaces as a 500.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
from fastapi import FastAPI, File, Form, Query, Request, UploadFile
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from app.errors import InvalidParameterError, TeachingError
from app.recordings import NotFoundError
from app.splines import OptimizationConfig
from app.studio import Studio

__all__ = ["MAX_UPLOAD_BYTES", "OptimizeRequest", "create_app"]

MAX_UPLOAD_BYTES = 64 * 2**20  # a 10-minute 8-channel 1 kHz sEMG export is about 40 MB
STATIC = Path(__file__).resolve().parents[2] / "static"


class UploadTooLargeError(Exception):
    pass


class OptimizeRequest(BaseModel):
    """Parameters of POST /api/recordings/{id}/optimize (defaults: paper 000's experiments)."""

    model_config = ConfigDict(populate_by_name=True, extra="forbid")

    rho_min: float = Field(0.005, description="tolerance at full stiffness [m]")
    rho_max: float = Field(0.025, description="tolerance of a relaxed hand [m]")
    rho_min_rot: float = Field(float(np.deg2rad(0.1)), description="orientation tolerance at full stiffness [rad]")
    rho_max_rot: float = Field(float(np.deg2rad(1.0)), description="orientation tolerance of a relaxed hand [rad]")
    lam: float = Field(1e-5, alias="lambda", description="smoothing weight lambda >= 0")
    constraint: str = Field("cylinder", description="box | ball | cylinder")
    time_budget_s: float = Field(30.0, description="give up after this many seconds")

    def config(self) -> OptimizationConfig:
        if not 0 < self.time_budget_s <= 60:
            raise InvalidParameterError(f"time_budget_s must be in (0, 60] s, got {self.time_budget_s}")
        return OptimizationConfig.from_mapping(self.model_dump())


async def _read_upload(upload: UploadFile | None, what: str) -> str | None:
    if upload is None:
        return None
    chunks, size = [], 0
    while chunk := await upload.read(1 << 20):
        size += len(chunk)
        if size > MAX_UPLOAD_BYTES:
            raise UploadTooLargeError(f"the {what} file is larger than {MAX_UPLOAD_BYTES // 2**20} MB")
        chunks.append(chunk)
    data = b"".join(chunks)
    if b"\x00" in data[:4096]:
        raise InvalidParameterError(f"the {what} file is binary, not CSV text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidParameterError(f"the {what} file is not UTF-8 text; it must be a CSV file") from None


def _validation_message(error: RequestValidationError) -> str:
    parts = []
    for item in error.errors():
        where = ".".join(str(p) for p in item.get("loc", []) if p not in ("body", "query", "path"))
        parts.append(f"{where or 'request'}: {item.get('msg', 'invalid')}")
    return "; ".join(parts) or "invalid request"


def create_app(studio: Studio, viser_url: str = "", scene_state=None) -> FastAPI:
    """The FastAPI application of the studio.

    Args:
        studio: the shared state.
        viser_url: where the page finds the 3D scene.
        scene_state: a callable returning what the 3D scene shows (GET /api/scene), if a GUI runs.
    """
    app = FastAPI(
        title="Teaching studio API",
        description="Programming by demonstration with an sEMG accuracy channel (shared/CONTRACT.md).",
        version="0.1.0",
    )

    @app.middleware("http")
    async def limit_body(request: Request, call_next):
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > MAX_UPLOAD_BYTES + 65536:
            return JSONResponse({"detail": f"request larger than {MAX_UPLOAD_BYTES // 2**20} MB"}, status_code=413)
        return await call_next(request)

    @app.exception_handler(NotFoundError)
    async def not_found(_: Request, error: NotFoundError):
        return JSONResponse({"detail": str(error)}, status_code=404)

    @app.exception_handler(TeachingError)
    async def invalid(_: Request, error: TeachingError):
        return JSONResponse({"detail": str(error)}, status_code=422)

    @app.exception_handler(UploadTooLargeError)
    async def too_large(_: Request, error: UploadTooLargeError):
        return JSONResponse({"detail": str(error)}, status_code=413)

    @app.exception_handler(RequestValidationError)
    async def bad_request(_: Request, error: RequestValidationError):
        return JSONResponse({"detail": _validation_message(error)}, status_code=422)

    @app.get("/api/health")
    def health() -> dict:
        return {"status": "ok"}

    @app.get("/api/config")
    def config() -> dict:
        return {"viser_url": viser_url, "max_upload_bytes": MAX_UPLOAD_BYTES}

    @app.get("/api/scene")
    def scene() -> dict:
        if scene_state is None:
            raise NotFoundError("no 3D scene runs in this server")
        return scene_state()

    @app.post("/api/calibration")
    async def post_calibration(
        file: Annotated[UploadFile, File(description="sEMG CSV of an MVC calibration")],
        rate: Annotated[float | None, Form(description="sampling rate if the file has no t column")] = None,
        mains: Annotated[float, Form(description="50 or 60 Hz")] = 50.0,
    ) -> dict:
        text = await _read_upload(file, "sEMG")
        result = studio.set_calibration_from_semg(text, rate, mains)
        return _calibration_body(result)

    @app.get("/api/calibration")
    def get_calibration() -> dict:
        if studio.calibration_result is None:
            raise NotFoundError("no calibration yet: POST an MVC recording to /api/calibration")
        return _calibration_body(studio.calibration_result)

    @app.get("/api/recordings")
    def list_recordings() -> list[dict]:
        return [entry.to_dict() for entry in studio.store.list()]

    @app.post("/api/recordings")
    async def post_recording(
        file: Annotated[UploadFile, File(description="demonstration CSV")],
        name: Annotated[str | None, Form(max_length=200)] = None,
        semg: Annotated[UploadFile | None, File(description="optional sEMG CSV on the same clock")] = None,
    ) -> dict:
        text = await _read_upload(file, "demonstration")
        semg_text = await _read_upload(semg, "sEMG") if semg is not None and semg.filename else None
        return studio.add_recording(text, name, semg_text).to_dict()

    @app.get("/api/recordings/{recording_id}")
    def get_recording(recording_id: str) -> dict:
        return studio.store.entry(studio.store.check_id(recording_id)).to_dict()

    @app.delete("/api/recordings/{recording_id}")
    def delete_recording(recording_id: str) -> dict:
        studio.delete_recording(recording_id)
        return {"deleted": recording_id}

    @app.post("/api/recordings/{recording_id}/optimize")
    def optimize(recording_id: str, request: OptimizeRequest | None = None) -> dict:
        studio.store.entry(studio.store.check_id(recording_id))
        result = studio.optimize(recording_id, (request or OptimizeRequest()).config())
        return result.report()

    @app.get("/api/recordings/{recording_id}/report.json")
    def report(recording_id: str) -> dict:
        return studio.latest(recording_id).report()

    @app.get("/api/recordings/{recording_id}/trajectory.csv")
    def trajectory(
        recording_id: str,
        rate: Annotated[float | None, Query(gt=0, le=2000, description="sample rate [Hz]")] = None,
    ) -> Response:
        text = studio.trajectory_csv(recording_id, rate)
        headers = {"Content-Disposition": f'attachment; filename="{recording_id}_trajectory.csv"'}
        return Response(text, media_type="text/csv", headers=headers)

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    return app


def _calibration_body(result) -> dict:
    body = result.calibration.to_dict()
    body["warnings"] = list(result.warnings)
    step = max(1, len(result.t) // 2000)
    body["envelope"] = {"t": result.t[::step].tolist(), "sum": result.envelope_sum[::step].tolist()}
    return body
