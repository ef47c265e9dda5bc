"""Routes of the robot-ready exports: trajectory CSV and ROS 2 MCAP, and the recording's placement.

Every export answers with ``X-Result-Id`` (the optimization it comes from), ``X-Time-Law``,
``X-Limits-Exceeded`` (the limit_ratios keys above 1, comma-separated; only when a limit is exceeded)
and ``X-First-Unreachable`` (``index=K; t=T; x=X; y=Y; z=Z`` of the first sample out of the Panda's
reach; only then, and the CSV then has no q1..q7 columns) and ``X-Collision`` (``index=K; t=T;
pair=A,B`` of the first sample at which the Panda collides with itself or the table; only then).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response, StreamingResponse
from pydantic import BaseModel, Field

from app.api.schema import PLACE_DESCRIPTION, checked_number
from app.parameters import specs
from app.robot import TIME_LAWS, ExportConfig, Placement
from app.selection import result_file_name
from app.splines import RATE

__all__ = ["ExportQuery", "export_config", "export_headers", "make_export", "router"]

router = APIRouter(prefix="/api/recordings", tags=["exports"])

_MEDIA_TYPES = {"csv": "text/csv", "mcap": "application/octet-stream"}


class ExportQuery(BaseModel):
    """The query of both exports: which optimization, at which rate, with which time law."""

    rate: checked_number(RATE) = None
    result: str | None = Field(None, max_length=40, description="an optimization's result_id (default: the latest)")
    time_law: str | None = Field(
        None, max_length=40, description=f"time law ({' | '.join(TIME_LAWS)}; default: the optimization's)"
    )
    speed: checked_number(next(s for s in specs(ExportConfig) if s.name == "speed")) = None


def export_headers(report: dict) -> dict[str, str]:
    """The response headers that flag an export: limits exceeded, first unreachable sample, time law."""
    headers = {"X-Time-Law": str(report.get("time_law", ""))}
    exceeded = report.get("limits_exceeded") or []
    if exceeded:
        headers["X-Limits-Exceeded"] = ", ".join(exceeded)
    ratios = {k: v for k, v in (report.get("limit_ratios") or {}).items() if v is not None}
    if ratios:
        headers["X-Limit-Ratios"] = "; ".join(f"{k}={v:.4g}" for k, v in ratios.items())
    limiting = report.get("limiting")
    if limiting:
        joint = f" of joint {limiting['joint']}" if limiting.get("joint") else ""
        headers["X-Limiting"] = f"{limiting['quantity']}{joint}={limiting['ratio']:.4g}"
    bad = report.get("first_unreachable")
    if bad:
        x, y, z = bad["position"]
        headers["X-First-Unreachable"] = f"index={bad['index']}; t={bad['t']:.6g}; x={x:.6g}; y={y:.6g}; z={z:.6g}"
    for hit in report.get("collisions") or []:
        headers["X-Collision"] = f"index={hit['index']}; t={hit['t']:.6g}; pair={','.join(hit['pair'])}"
    return headers


def _studio(request: Request):
    return request.app.state.studio


def export_config(query: ExportQuery) -> ExportConfig | None:
    """The time law and speed a query asks (None: the result's own, at the recording's placement).

    The result's own values fill what the query leaves out (:meth:`Studio.export` does it, with the one
    lookup of the request)."""
    if query.time_law is None and query.speed is None:
        return None
    return {"time_law": query.time_law, "speed": query.speed}


def resolve_export(studio, stored, asked: dict | None) -> ExportConfig | None:
    """The ExportConfig of a query's time law and speed over the stored result's, at the current placement."""
    if asked is None:
        return None
    base = stored.export
    placement = studio.placement(stored.recording_id)
    return ExportConfig(asked["time_law"] or base.time_law, asked["speed"] or base.speed, placement)


def make_export(studio, recording_id: str, query: ExportQuery, kind: str):
    """One export, one lookup of its result (in a worker thread): Studio.export with the query's overrides."""
    stored = studio.result(recording_id, query.result)
    export = resolve_export(studio, stored, export_config(query))
    return studio.export_of(stored, kind, query.rate, export)


async def _download(request: Request, recording_id: str, query: ExportQuery, suffix: str) -> Response:
    """One export (``suffix`` csv or mcap) of the stored result, with the query's overrides of its export config."""
    studio = _studio(request)
    made = await run_in_threadpool(make_export, studio, recording_id, query, suffix)
    name = result_file_name(made.stored, f"trajectory.{suffix}", query.rate, made.config)
    headers = export_headers(made.report) | {
        "Content-Disposition": f'attachment; filename="{name}"',
        "X-Result-Id": made.stored.result_id,
    }
    if made.body is None:  # a large CSV, written while it is sent (never held whole in memory)
        return StreamingResponse(made.chunks, media_type=_MEDIA_TYPES[suffix], headers=headers)
    return Response(made.body, media_type=_MEDIA_TYPES[suffix], headers=headers)


@router.get("/{recording_id}/trajectory.csv")
async def trajectory_csv(request: Request, recording_id: str, query: Annotated[ExportQuery, Query()]) -> Response:
    """The trajectory CSV of an optimization (``?result=ID`` or the latest), placed and timed."""
    return await _download(request, recording_id, query, "csv")


@router.get("/{recording_id}/trajectory.mcap")
async def trajectory_mcap(request: Request, recording_id: str, query: Annotated[ExportQuery, Query()]) -> Response:
    """The same trajectory as ROS 2 MCAP: trajectory_msgs/msg/JointTrajectory and nav_msgs/msg/Path."""
    return await _download(request, recording_id, query, "mcap")


@router.get("/{recording_id}/placement")
async def get_placement(request: Request, recording_id: str) -> dict:
    """Where the recording is placed in the robot's frame: {"translation": [x, y, z], "yaw_deg": yaw}."""
    studio = _studio(request)
    await run_in_threadpool(studio.store.entry, recording_id)
    return (await run_in_threadpool(studio.placement, recording_id)).to_dict()


@router.put("/{recording_id}/placement")
async def put_placement(
    request: Request,
    recording_id: str,
    place: Annotated[
        list[float] | dict[str, float | list[float]] | str, Body(embed=True, description=PLACE_DESCRIPTION)
    ],
) -> dict:
    """Place the recording (saved with it; a bundled sample's placement is kept until the studio stops)."""
    placement = Placement.from_value(place)
    return (await run_in_threadpool(_studio(request).set_placement, recording_id, placement)).to_dict()
