"""The ``--semg`` / ``--calibration`` pair shared by the subcommands that read a demonstration, and
the reading of an sEMG file with ``--semg-rate``."""

from __future__ import annotations

import argparse

from app.cli.options import warn_no_effect
from app.demonstration import Demonstration

__all__ = ["read_semg_file", "with_semg_stiffness"]


def read_semg_file(path: str, semg_rate: float | None):
    """The sEMG recording of a file; warns when --semg-rate is given for a file whose t column gives the rate."""
    from app.io import read_semg
    from app.io.semg import MissingRateError

    try:
        recording = read_semg(path, semg_rate)
    except MissingRateError as error:
        raise MissingRateError(f"{path}: {error} with --semg-rate HZ") from None
    if semg_rate is not None and recording.timed:
        warn_no_effect(
            f"--semg-rate {semg_rate:g}",
            f"{path} has a t column, whose times give its rate ({recording.rate_hz:g} Hz)",
            "it applies to a file without a t column",
        )
    return recording


def with_semg_stiffness(demo: Demonstration, args: argparse.Namespace) -> Demonstration:
    """The demonstration with its stiffness from --semg and --calibration (both required together)."""
    from app.errors import InvalidParameterError
    from app.io import read_calibration
    from app.semg import semg_stiffness_for_demonstration

    if not (args.semg and args.calibration):
        raise InvalidParameterError("--semg and --calibration go together: give both files")
    alignment = getattr(args, "semg_alignment", None) or "centred"
    return semg_stiffness_for_demonstration(
        demo, read_semg_file(args.semg, args.semg_rate), read_calibration(args.calibration), alignment
    )
