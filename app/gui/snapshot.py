"""What the scene shows, as one immutable value the loop publishes each tick.

``GET /api/scene`` and the tests read :meth:`SceneSnapshot.to_dict` of the newest snapshot from
any thread: the loop replaces the reference in one step, so a reader never sees half a tick.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["SceneSnapshot"]


@dataclass(frozen=True)
class SceneSnapshot:
    """The scene at the end of one tick (see docs/api.md, ``GET /api/scene``)."""

    recording: str | None = None
    result_id: str | None = None
    version: int = 0
    status: str = "ready"
    n_control_points: int | None = None
    rho_min: float | None = None
    rho_max: float | None = None
    lam: float | None = None
    constraint: str | None = None
    max_violation_ratio: float | None = None
    solve_ms: float = 0.0
    tick_ms: float = 0.0
    scene_updates: int = 0
    take_active: bool = False
    take_samples: int = 0
    take_seconds: float = 0.0
    mode: str = "teach"
    guide_law: str | None = None
    optimizing: bool = False
    out_of_reach: int = 0  # samples of the demonstration out of the Panda's reach
    optimized_out_of_reach: int | None = None  # samples of the optimized path (None until it is drawn)

    def to_dict(self) -> dict:
        out = asdict(self)
        out["lambda"] = out.pop("lam")
        out["recording_take"] = {
            "active": out.pop("take_active"),
            "samples": out.pop("take_samples"),
            "seconds": out.pop("take_seconds"),
        }
        return out
