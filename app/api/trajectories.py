"""Routes of the robot-ready exports: trajectory CSV and ROS 2 MCAP, and the recording's placement.

Every export answers with ``X-Result-Id`` (the optimization it comes from), ``X-Time-Law``,
``X-Limits-Exceeded`` (the limit_ratios keys above 1, comma-separated; only when a limit is exceeded)
and ``X-First-Unreachable`` (``index=K; t=T; x=X; y=Y; z=Z`` of the first sample out of the Panda's
reach; only then, and the CSV then has no q1..q7 columns).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response

from app.api.schema import PLACE_DESCRIPTION
from app.robot import TIME_LAWS, ExportConfig, Placement
from app.splines import MAX_RATE_HZ

__all__ = ["export_headers", "router"]

router = APIRouter(prefix="/api/recordings", tags=["exports"])

ResultQuery = Annotated[
    str | None, Query(max_length=40, description="an optimization's result_id (default: the latest)")
]
RateQuery = Annotated[float | None, Query(gt=0, le=MAX_RATE_HZ, description="sample rate [Hz]")]
TimeLawQuery = Annotated[
    str | None,
    Query(max_length=40, description=f"time law ({' | '.join(TIME_LAWS)}; default: the optimization's)"),
]
SpeedQuery = Annotated[float | None, Query(gt=0, description="tool speed of the constant-speed law [m/s]")]


def export_headers(report: dict) -> dict[str, str]:
    """The response headers that flag an export: limits exceeded, first unreachable sample, time law."""
    headers = {"X-Time-Law": str(report.get("time_law", ""))}
    exceeded = report.get("limits_exceeded") or []
    if exceeded:
        headers["X-Limits-Exceeded"] = ", ".join(exceeded)
    bad = report.get("first_unreachable")
    if bad:
        x, y, z = bad["position"]
        headers["X-First-Unreachable"] = f"index={bad['index']}; t={bad['t']:.6g}; x={x:.6g}; y={y:.6g}; z={z:.6g}"
    return headers


def _studio(request: Request):
    return request.app.state.studio


async def _export(request: Request, recording_id: str, result, time_law, speed):
    """The stored result and the export config: the optimization's, with the query's overrides."""
    studio = _studio(request)
    stored = await run_in_threadpool(studio.result, recording_id, result)
    export = None
    if time_law is not None or speed is not None:
        base = stored.export
        placement = await run_in_threadpool(studio.placement, recording_id)
        export = ExportConfig(time_law or base.time_law, speed or base.speed, placement)
    return studio, stored, export


async def _headers(studio, stored, export, suffix: str) -> dict[str, str]:
    trajectory = await run_in_threadpool(studio.trajectory, stored.recording_id, stored.result_id, export)
    name = f"{stored.recording_id}_{stored.result_id}_trajectory.{suffix}"
    return export_headers(trajectory.report()) | {
        "Content-Disposition": f'attachment; filename="{name}"',
        "X-Result-Id": stored.result_id,
    }


@router.get("/{recording_id}/trajectory.csv")
async def trajectory_csv(
    request: Request,
    recording_id: str,
    rate: RateQuery = None,
    result: ResultQuery = None,
    time_law: TimeLawQuery = None,
    speed: SpeedQuery = None,
) -> Response:
    """The trajectory CSV of an optimization (``?result=ID`` or the latest), placed and timed."""
    studio, stored, export = await _export(request, recording_id, result, time_law, speed)
    text = await run_in_threadpool(studio.trajectory_csv, recording_id, rate, True, stored.result_id, export)
    headers = await _headers(studio, stored, export, "csv")
    return Response(text, media_type="text/csv", headers=headers)


@router.get("/{recording_id}/trajectory.mcap")
async def trajectory_mcap(
    request: Request,
    recording_id: str,
    rate: RateQuery = None,
    result: ResultQuery = None,
    time_law: TimeLawQuery = None,
    speed: SpeedQuery = None,
) -> Response:
    """The same trajectory as ROS 2 MCAP: trajectory_msgs/msg/JointTrajectory and nav_msgs/msg/Path."""
    studio, stored, export = await _export(request, recording_id, result, time_law, speed)
    data = await run_in_threadpool(studio.trajectory_mcap, recording_id, rate, stored.result_id, export)
    headers = await _headers(studio, stored, export, "mcap")
    return Response(data, media_type="application/octet-stream", headers=headers)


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
