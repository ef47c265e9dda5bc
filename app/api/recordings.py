"""Routes of the recordings: list, upload, delete, optimize, and each optimization's exports."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Query, Request, UploadFile
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, Response

from app.api.schema import OptimizeRequest
from app.api.trajectories import ExportQuery, export_headers, make_export
from app.api.uploads import read_upload
from app.robot import ExportConfig, Placement
from app.robot.export_size import check_export_size
from app.selection import result_file_name
from app.splines import OptimizationConfig
from app.splines.config import HTTP_TIME_BUDGET_S

__all__ = ["router"]

router = APIRouter(prefix="/api/recordings", tags=["recordings"])


def _studio(request: Request):
    return request.app.state.studio


@router.get("")
async def list_recordings(request: Request) -> list[dict]:
    """Every recording (the user's and the bundled samples), from the metadata written at save time."""
    entries = await run_in_threadpool(_studio(request).store.list)
    return [entry.to_dict() for entry in entries]


@router.post("")
async def post_recording(
    request: Request,
    file: Annotated[UploadFile, File(description="demonstration CSV")],
    name: Annotated[str | None, Form(max_length=200)] = None,
    semg: Annotated[UploadFile | None, File(description="optional sEMG CSV on the same clock")] = None,
) -> dict:
    """Store a demonstration (and its sEMG); parsed and written off the event loop."""
    text = await read_upload(file, "demonstration")
    semg_text = await read_upload(semg, "sEMG") if semg is not None and semg.filename else None
    entry = await run_in_threadpool(_studio(request).add_recording, text, name, semg_text)
    return entry.to_dict()


@router.get("/{recording_id}")
async def get_recording(request: Request, recording_id: str) -> dict:
    """One recording's entry."""
    studio = _studio(request)
    return (await run_in_threadpool(studio.store.entry, recording_id)).to_dict()


@router.delete("/{recording_id}")
async def delete_recording(request: Request, recording_id: str) -> dict:
    """Delete exactly this recording's files and its results; bundled samples are refused (403)."""
    await run_in_threadpool(_studio(request).delete_recording, recording_id)
    return {"deleted": recording_id}


def _optimize(studio, recording_id: str, config, export: ExportConfig, place):
    stored = studio.optimize(recording_id, config, export, place)
    # The export asked with it must fit (from its parameters, no IK): refused now rather than at download.
    check_export_size(stored.result, export.with_placement(studio.placement(recording_id)))
    return stored


@router.post("/{recording_id}/optimize")
async def optimize(
    request: Request, response: Response, recording_id: str, body: OptimizeRequest | None = None
) -> dict:
    """Optimize on the bounded pool; answers as soon as the splines are solved, with the result's identity
    (``result_id``) and the export asked (``export``: time law, speed). The export's figures (duration,
    limit ratios, reach) come with ``report.json`` and the downloads, computed once per result and time
    law. ``place`` places (and saves) the recording first."""
    studio = _studio(request)
    values = body.config_values() if body is not None else {}
    if values.get("time_budget_s") is None:
        values["time_budget_s"] = HTTP_TIME_BUDGET_S
    config = OptimizationConfig.from_mapping(values)
    export = ExportConfig.from_mapping({k: v for k, v in values.items() if k != "place"})
    place = Placement.from_value(values["place"]) if values.get("place") is not None else None
    stored = await run_in_threadpool(_optimize, studio, recording_id, config, export, place)
    response.headers.update({"X-Result-Id": stored.result_id, "X-Time-Law": stored.export.time_law.value})
    return stored.report()


@router.get("/{recording_id}/history")
async def history(request: Request, recording_id: str) -> list[dict]:
    """The optimizations of this recording kept by the running studio, oldest first."""
    studio = _studio(request)
    return [stored.summary() for stored in await run_in_threadpool(studio.history, recording_id)]


@router.get("/{recording_id}/report.json")
async def report(request: Request, recording_id: str, query: Annotated[ExportQuery, Query()]) -> JSONResponse:
    """The report of an optimization (``?result=ID``, or the latest: the last one to finish), its export's part
    for the optimization's time law or the one asked (``time_law``, ``speed``): the page reads the limit
    ratios from it before a download."""
    made = await run_in_threadpool(make_export, _studio(request), recording_id, query, "report")
    name = result_file_name(made.stored, "report.json", None, made.config)
    headers = export_headers(made.report) | {"Content-Disposition": f'inline; filename="{name}"'}
    return JSONResponse(made.report, headers=headers)
