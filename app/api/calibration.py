"""Routes of the MVC calibration (paper 000 eq. 2)."""

from __future__ import annotations

import dataclasses
from typing import Annotated

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.concurrency import run_in_threadpool

from app.api.schema import checked_number
from app.api.uploads import read_upload
from app.io.semg import MissingRateError
from app.parameters import js_number, parse_number, spec_of
from app.recordings import NotFoundError
from app.semg.filters import EmgChainConfig

__all__ = ["router"]

router = APIRouter(prefix="/api/calibration", tags=["calibration"])

RATE = dataclasses.replace(  # the chain's declared rate range, for a file that does not carry its times
    spec_of(EmgChainConfig, "rate_hz"), name="rate", key="rate", default=None,
    help="sampling rate of a file without a t column", flag="--rate",
)  # fmt: skip
MAINS = dataclasses.replace(spec_of(EmgChainConfig, "mains_hz"), key="mains")  # the notch's declared choices


@router.post("")
async def post_calibration(
    request: Request,
    file: Annotated[UploadFile, File(description="sEMG CSV of an MVC calibration")],
    rate: Annotated[checked_number(RATE), Form()] = None,
    mains: Annotated[
        str | None,
        Form(
            max_length=100,  # a number's longest text (parse_number); longer is refused unread
            description=f"{MAINS.help}: {' or '.join(MAINS.choices)} {MAINS.unit} (default {js_number(MAINS.default)})",
        ),
    ] = None,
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
    """The mains frequency of the form (the declared default when absent), or the message naming 50 | 60."""
    if text is None:
        return float(MAINS.default)
    MAINS.check(text)
    return float(parse_number(text))


@router.get("")
async def get_calibration(request: Request) -> dict:
    """The current calibration, with its envelope for the plot."""
    body = request.app.state.studio.calibration_body()
    if body is None:
        raise NotFoundError("no calibration yet: POST an MVC recording to /api/calibration")
    return body
