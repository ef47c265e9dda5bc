"""What the studio derives from a result for its exports, computed once and kept bounded in bytes.

Per result: the joint path (the IK, per placement and joints), the timed path (per time law, computed
inside the optimizations' admission limit, then sampled at any rate) and the export files (CSV, MCAP,
per rate). A file larger than EXPORT_KEPT_BYTES is written while it is sent, a block of rows at a
time, and never kept. What belongs to a result no longer kept is dropped with it.
"""

from __future__ import annotations

from collections.abc import Callable

from app.io.report import trajectory_csv_chunks
from app.results import ByteCache
from app.robot import ExportConfig
from app.robot.export_size import check_export_size
from app.robot.placed_path import joint_path, path_bytes
from app.robot.timed_path import TimedPath, timed_path
from app.splines.config import HTTP_TIME_BUDGET_S
from app.studio.admission import Admission, LargeExports
from app.studio.stored import Export, StoredResult

__all__ = ["EXPORT_KEPT_BYTES", "EXPORT_WAIT_S", "LARGE_EXPORT_ROWS", "ExportCache"]

TIMED_BYTES = 256 * 2**20  # joint paths (the IK per result) and timed paths (per time law) kept, each at most
EXPORTS_BYTES = 256 * 2**20  # export files (CSV, MCAP) kept in memory
EXPORT_KEPT_BYTES = 16 * 2**20  # a larger export is written on the fly, a block of rows at a time, never kept
EXPORT_WAIT_S = HTTP_TIME_BUDGET_S  # an export waits at most this long for a free slot (the optimizations' slots)
LARGE_EXPORT_ROWS = 200_000  # an MCAP of more rows (or a CSV written while it is sent) is a large export
_CSV_ROW_BYTES = 20  # bytes per value of a trajectory CSV row (%.17g and a comma), for the size estimate


class ExportCache:
    """The joint paths, timed paths and export files of the studio's results.

    Args:
        admission: the slots a timed path is computed in (the optimizations').
        kept: whether a result is still kept (what is derived from one that is not is not kept either).
    """

    def __init__(self, admission: Admission, kept: Callable[[StoredResult], bool]) -> None:
        self.admission = admission
        self.kept = kept
        self.large = LargeExports()
        self.paths = ByteCache(TIMED_BYTES, path_bytes)  # (recording, result, placement, joints) -> the IK's path
        self.timed_paths = ByteCache(TIMED_BYTES, lambda timed: timed.nbytes)  # (recording, result, timing) -> it
        self.files = ByteCache(EXPORTS_BYTES, len, EXPORT_KEPT_BYTES)  # (..., rate, kind) -> CSV or MCAP bytes

    def forget(self, recording_id: str) -> None:
        """Drop everything derived from a recording's results."""
        for cache in (self.paths, self.timed_paths, self.files):
            cache.forget(lambda key: key[0] == recording_id)

    @staticmethod
    def _timing_key(config: ExportConfig) -> tuple:
        """What a timed path depends on: placement, time law (and speed, for constant-speed), joints."""
        speed = config.speed if config.time_law.value == "constant-speed" else None
        return (config.placement, config.time_law, speed, config.joints)

    def timed(self, stored: StoredResult, config: ExportConfig) -> TimedPath:
        """The robot's part of a result under a time law: computed once (inside the optimizations'
        admission limit), then sampled at any rate.

        Raises:
            InvalidParameterError: the export is too large for its parameters (before any IK).
            BusyError, BudgetExceededError: as the optimizations', when it must be computed.
        """
        key = (stored.recording_id, stored.result_id, *self._timing_key(config))
        hit = self.timed_paths.peek(key)
        if hit is not None:
            return hit
        check_export_size(stored.result, config)  # from the parameters alone, before the IK
        kept = lambda: self.kept(stored)  # noqa: E731 (a result deleted meanwhile keeps nothing)
        path_key = (stored.recording_id, stored.result_id, config.placement, config.joints)

        def build() -> TimedPath:
            with self.admission.slot(EXPORT_WAIT_S, "the export"):
                path = self.paths.get(
                    path_key, lambda: joint_path(stored.result, config.placement, config.joints), kept
                )
                return timed_path(stored.result, config, path=path)

        return self.timed_paths.get(key, build, kept)

    def export(self, stored: StoredResult, config: ExportConfig, kind: str) -> Export:
        """One export of a result under a complete export config (its rate included).

        Args:
            kind: ``csv``, ``mcap`` or ``report`` (the report alone).
        """
        recording_id = stored.recording_id
        check_export_size(stored.result, config)
        timed = self.timed(stored, config)
        report = timed.report(config.rate_hz)
        if kind == "report":
            return Export(stored, config, stored.report() | report, None, None)
        key = (recording_id, stored.result_id, *self._timing_key(config), config.rate_hz, kind)
        body = self.files.peek(key)
        if body is not None:
            return Export(stored, config, report, body, None)
        rows = report["n_trajectory_samples"]
        if kind == "csv":
            width = len(next(timed.blocks(config.rate_hz, rows=1))[0])
            chunks = trajectory_csv_chunks(block[0] for block in timed.blocks(config.rate_hz))
            if rows * width * _CSV_ROW_BYTES > EXPORT_KEPT_BYTES:  # written while it is sent, a block at a time
                return Export(stored, config, report, None, self.large.stream(chunks))
            body = b"".join(chunks)
        elif kind == "mcap":
            from app.io.mcap import trajectory_mcap

            with self.large.held(rows > LARGE_EXPORT_ROWS):
                trajectory = timed.trajectory(config.rate_hz)
                metadata = {"recording_id": recording_id, "result_id": stored.result_id} | report
                body = trajectory_mcap(
                    trajectory.columns, trajectory.joint_velocities, trajectory.joint_accelerations, metadata
                )
        else:
            raise ValueError(f"unknown export kind {kind!r}")
        self.files.put(key, body, lambda: self.kept(stored))
        return Export(stored, config, report, body, None)
