"""The ``--semg`` / ``--calibration`` pair shared by the subcommands that read a demonstration."""

from __future__ import annotations

import argparse

from app.demonstration import Demonstration

__all__ = ["with_semg_stiffness"]


def with_semg_stiffness(demo: Demonstration, args: argparse.Namespace) -> Demonstration:
    """The demonstration with its stiffness from --semg and --calibration (both required together)."""
    from app.errors import InvalidParameterError
    from app.io import read_calibration, read_semg
    from app.semg import semg_stiffness_for_demonstration

    if not (args.semg and args.calibration):
        raise InvalidParameterError("--semg and --calibration go together: give both files")
    alignment = getattr(args, "semg_alignment", None) or "centred"
    return semg_stiffness_for_demonstration(
        demo, read_semg(args.semg, args.semg_rate), read_calibration(args.calibration), alignment
    )
