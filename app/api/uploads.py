"""Reading an uploaded file: size-limited, text only, decoded off the event loop."""

from __future__ import annotations

from fastapi import UploadFile
from fastapi.concurrency import run_in_threadpool

from app.errors import InvalidParameterError, TeachingError

__all__ = ["MAX_UPLOAD_BYTES", "UploadTooLargeError", "read_upload"]

MAX_UPLOAD_BYTES = 64 * 2**20  # a 10-minute 8-channel 1 kHz sEMG export is about 40 MB


class UploadTooLargeError(TeachingError):
    """An uploaded file is over MAX_UPLOAD_BYTES."""


async def read_upload(upload: UploadFile | None, what: str) -> str | None:
    """The text of an uploaded file, or None when there is none (decoded off the event loop)."""
    if upload is None:
        return None
    chunks, size = [], 0
    while chunk := await upload.read(1 << 20):
        size += len(chunk)
        if size > MAX_UPLOAD_BYTES:
            raise UploadTooLargeError(f"the {what} file is larger than {MAX_UPLOAD_BYTES // 2**20} MB")
        chunks.append(chunk)
    return await run_in_threadpool(_decode, chunks, what)


def _decode(chunks: list[bytes], what: str) -> str:
    data = b"".join(chunks)
    if b"\x00" in data[:4096]:
        raise InvalidParameterError(f"the {what} file is binary, not CSV text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidParameterError(f"the {what} file is not UTF-8 text; it must be a CSV file") from None
