"""The shared selection: which recording and parameters the page and the 3D panel show (docs/api.md)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, ConfigDict, Field

from app.parameters import specs
from app.splines import OptimizationConfig

__all__ = ["SelectionRequest", "router"]

router = APIRouter(prefix="/api/selection", tags=["selection"])


class SelectionRequest(BaseModel):
    """A change of the selection; fields left out stay as they are."""

    model_config = ConfigDict(extra="forbid")

    recording_id: str | None = Field(None, max_length=200, description="the recording to show")
    parameters: dict[str, Any] | None = Field(
        None, description="optimization parameters by their HTTP key (SI units), checked like POST .../optimize"
    )
    result_id: str | None = Field(None, max_length=40, description="the optimization to show")


def _check(studio, body: SelectionRequest) -> dict:
    changes: dict[str, Any] = {}
    if body.recording_id is not None:
        studio.store.entry(studio.store.check_id(body.recording_id))  # 404 for an unknown recording
        changes["recording_id"] = body.recording_id
    if body.parameters is not None:
        keys = {spec.key for spec in specs(OptimizationConfig)}
        unknown = sorted(set(body.parameters) - keys)
        if unknown:
            from app.errors import InvalidParameterError

            raise InvalidParameterError(f"unknown parameters {unknown}; valid: {', '.join(sorted(keys))}")
        current = studio.selection.get().parameters
        OptimizationConfig.from_mapping({**current, **body.parameters})  # refuses what optimize would refuse
        changes["parameters"] = body.parameters
    if body.result_id is not None:
        recording_id = changes.get("recording_id") or studio.selection.get().recording_id
        studio.result(recording_id, body.result_id)  # 404 for an unknown result
        changes["result_id"] = body.result_id
    return changes


@router.get("")
async def get_selection(request: Request) -> dict:
    """The selection both faces show: recording_id, parameters (SI units), result_id, version, source."""
    return request.app.state.studio.selection.get().to_dict()


@router.put("")
async def put_selection(request: Request, body: SelectionRequest) -> dict:
    """Change the selection (the 3D scene follows); the answer is the new selection."""
    studio = request.app.state.studio
    changes = await run_in_threadpool(_check, studio, body)
    return studio.selection.update("page", **changes).to_dict()
