"""The file formats of docs/formats.md, read from text and written atomically.

Readers take text (what an upload or a file holds) and return the core's dataclasses; writers
never leave a half-written file.
"""

from app.io.atomic import (
    PRIVATE,
    atomic_write_bytes,
    atomic_write_text,
    json_ready,
    remove_stale_parts,
    write_json,
)
from app.io.demonstration import demonstration_csv, parse_demonstration_csv, read_demonstration
from app.io.mcap import read_trajectory_mcap, trajectory_mcap
from app.io.report import (
    ReportResult,
    read_report_result,
    read_report_spline,
    read_report_splines,
    report_trajectory,
    trajectory_csv,
)
from app.io.semg import parse_calibration_json, parse_semg_csv, read_calibration, read_semg, semg_csv
from app.io.table import MAX_ROWS, MAX_TIME_S, csv_text, numeric_table, read_text

__all__ = [
    "MAX_ROWS",
    "MAX_TIME_S",
    "PRIVATE",
    "atomic_write_bytes",
    "atomic_write_text",
    "csv_text",
    "demonstration_csv",
    "numeric_table",
    "parse_calibration_json",
    "parse_demonstration_csv",
    "parse_semg_csv",
    "read_calibration",
    "read_demonstration",
    "read_trajectory_mcap",
    "ReportResult",
    "read_report_result",
    "read_report_spline",
    "read_report_splines",
    "read_semg",
    "read_text",
    "remove_stale_parts",
    "report_trajectory",
    "semg_csv",
    "trajectory_csv",
    "trajectory_mcap",
    "json_ready",
    "write_json",
]
