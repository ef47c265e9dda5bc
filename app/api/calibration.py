"""Routes of the MVC calibration (paper 000 eq. 2)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.concurrency import run_in_threadpool

from app.api.uploads import read_upload
from app.recordings import NotFoundError

__all__ = ["router"]

router = APIRouter(prefix="/api/calibration", tags=["calibration"])


@router.post("")
async def post_calibration(
    request: Request,
    file: Annotated[UploadFile, File(description="sEMG CSV of an MVC calibration")],
    rate: Annotated[float | None, Form(description="sampling rate if the file has no t column")] = None,
    mains: Annotated[float, Form(description="50 or 60 Hz")] = 50.0,
) -> dict:
    """Calibrate from three maximum contractions; saved atomically as the current calibration."""
    studio = request.app.state.studio
    text = await read_upload(file, "sEMG")
    await run_in_threadpool(studio.set_calibration_from_semg, text, rate, mains)
    return studio.calibration_body()


@router.get("")
async def get_calibration(request: Request) -> dict:
    """The current calibration, with its envelope for the plot."""
    body = request.app.state.studio.calibration_body()
    if body is None:
        raise NotFoundError("no calibration yet: POST an MVC recording to /api/calibration")
    return body
