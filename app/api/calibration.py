"""Routes of the MVC calibration (paper 000 eq. 2)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.concurrency import run_in_threadpool

from app.api.schema import checked_number
from app.api.uploads import read_upload
from app.io.semg import MissingRateError
from app.parameters import ParameterSpec, parse_number
from app.recordings import NotFoundError
from app.semg.filters import DEFAULT_MAINS_HZ, MAINS_HZ, MAX_SEMG_RATE_HZ

__all__ = ["router"]

router = APIRouter(prefix="/api/calibration", tags=["calibration"])

RATE = ParameterSpec(
    name="rate", default=None, help="sampling rate of a file without a t column", unit="Hz", low=0.0, low_open=True,
    high=MAX_SEMG_RATE_HZ,
)  # fmt: skip
MAINS = ParameterSpec(name="mains", default=DEFAULT_MAINS_HZ, help="mains frequency to notch", unit="Hz",
                      choices=tuple(f"{m:g}" for m in MAINS_HZ))  # fmt: skip


@router.post("")
async def post_calibration(
    request: Request,
    file: Annotated[UploadFile, File(description="sEMG CSV of an MVC calibration")],
    rate: Annotated[checked_number(RATE), Form()] = None,
    mains: Annotated[str | None, Form(max_length=10, description="50 or 60 Hz (default 50)")] = None,
) -> dict:
    """Calibrate from three maximum contractions; saved atomically as the current calibration.

    A large file is parsed in a child process, like an upload (the event loop and /api/health keep answering)."""
    studio = request.app.state.studio
    mains_hz = _mains(mains)
    text = await read_upload(file, "sEMG")
    try:
        await run_in_threadpool(studio.set_calibration_from_semg, text, rate, mains_hz)
    except MissingRateError as error:
        raise MissingRateError(f"{error} in the form's rate field") from None
    return studio.calibration_body()


def _mains(text: str | None) -> float:
    """The mains frequency of the form (DEFAULT_MAINS_HZ when absent), or the message naming 50 | 60."""
    if text is None:
        return DEFAULT_MAINS_HZ
    try:
        value = parse_number(text)
    except ValueError:
        value = None
    MAINS.check(f"{value:g}" if value in MAINS_HZ else text)
    return float(value)


@router.get("")
async def get_calibration(request: Request) -> dict:
    """The current calibration, with its envelope for the plot."""
    body = request.app.state.studio.calibration_body()
    if body is None:
        raise NotFoundError("no calibration yet: POST an MVC recording to /api/calibration")
    return body
