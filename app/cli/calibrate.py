"""``calibrate``: the MVC calibration of an sEMG recording (paper 000 eq. 2)."""

from __future__ import annotations

import argparse
import sys

from app.cli._live import add_stream_options, calibrate_from_stream, check_source
from app.cli.options import MAINS, SEMG_RATE, add_config_options, add_parameter_option

__all__ = ["register"]


def register(sub) -> None:
    """Add the calibrate subcommand."""
    cal = sub.add_parser(
        "calibrate",
        help="MVC calibration from an sEMG recording or a live LSL stream",
        description="Detect the maximum voluntary contractions (three expected) and compute e_max (paper 000 eq. 2), "
        "from a recording, or from a live stream with --stream (a guided capture: three prompted contractions).",
    )
    cal.add_argument(
        "semg", nargs="?", metavar="SEMG.csv", help="sEMG recording (t, ch1..chN; header and t column optional)"
    )
    cal.add_argument("--out", required=True, metavar="CAL.json", help="write the calibration JSON here")
    add_parameter_option(cal, SEMG_RATE, metavar="HZ")
    add_parameter_option(cal, MAINS, dest="mains", default=MAINS.default)
    add_stream_options(cal)
    from app.lsl.capture import CaptureProtocol  # its declaration only; LSL is not touched before --lsl-scope

    capture = cal.add_argument_group("the guided capture (with --stream)")
    add_config_options(capture, CaptureProtocol)
    cal.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Calibrate and write the calibration JSON."""
    from app.cli.semg_input import read_semg_file
    from app.io import write_json
    from app.semg import calibrate

    if check_source(args) == "stream":
        result = calibrate_from_stream(args)
    else:
        from app.io.semg import check_calibration_length

        recording = read_semg_file(args.semg, args.semg_rate)
        check_calibration_length(recording)
        result = calibrate(recording.signal, recording.rate_hz, args.mains)
    write_json(args.out, result.calibration.to_dict())
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    windows = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in result.calibration.windows)
    print(f"e_max = {result.calibration.e_max:.6g} from {len(result.calibration.windows)} contractions ({windows})")
