"""What the studio hands out: one stored optimization of a recording, and one export of it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from app.robot import ExportConfig
from app.splines import OptimizationResult

__all__ = ["Export", "StoredResult"]


@dataclass(frozen=True)
class StoredResult:
    """One optimization of one recording, with its identity.

    Attributes:
        result_id: unique id of this optimization (``GET ...?result=ID`` fetches its exports).
        recording_id: the recording it optimized.
        result: the optimized trajectory.
        created: ISO 8601 time it finished.
        seconds: how long it took, waiting included [s].
        export: the time law and speed asked with it (its exports use them; the placement is the
            recording's current one).
        origin: who asked for it: ``"api"`` (an HTTP caller) or ``"scene"`` (the 3D scene).
    """

    result_id: str
    recording_id: str
    result: OptimizationResult
    created: str
    seconds: float
    export: ExportConfig = ExportConfig()
    origin: str = "api"

    def report(self) -> dict:
        """The report JSON (docs/formats.md) with this result's identity and the export asked with it
        (``export``: time law, speed; the export's figures come with report.json and the downloads)."""
        report = self.result.report()
        report["J2"] = _roughness(report["J2"])
        if isinstance(report.get("orientation"), dict):
            report["orientation"]["J2"] = _roughness(report["orientation"]["J2"])
        asked = {"time_law": self.export.time_law.value, "speed": self.export.speed}
        return report | {"result_id": self.result_id, "recording_id": self.recording_id, "export": asked}

    def summary(self) -> dict:
        """One row of the optimization history."""
        config, position = self.result.config, self.result.position
        return {
            "result_id": self.result_id,
            "created": self.created,
            "rho_min": config.rho_min,
            "rho_max": config.rho_max,
            "lambda": config.lam,
            "constraint": config.constraint.value,
            "n_control_points": position.spline.n_control_points,
            "max_violation_ratio": position.max_violation_ratio,
            "J2": _roughness(position.J2),
            "seconds": self.seconds,
            "compute_seconds": self.result.compute_seconds,
            "origin": self.origin,
        }


def _roughness(j2: float) -> float:
    """J2 as shown: an integral of a square is >= 0, so a rounding residue below 0 (-2e-15) shows as 0."""
    return max(float(j2), 0.0)


@dataclass(frozen=True)
class Export:
    """One export of a result (app.studio.Studio.export).

    Attributes:
        stored: the result it comes from.
        config: the export's time law, speed, placement, rate and joints.
        report: the export's part of the report at this rate (the whole report for ``report``).
        body: the file's bytes, or None when it is written in blocks.
        chunks: the file's bytes a block of rows at a time (a large CSV), else None.
    """

    stored: StoredResult
    config: ExportConfig
    report: dict
    body: bytes | None
    chunks: Iterator[bytes] | None

    def content(self) -> bytes:
        """The whole file (a large CSV's blocks joined; use ``chunks`` to send it a block at a time)."""
        return self.body if self.body is not None else b"".join(self.chunks)
