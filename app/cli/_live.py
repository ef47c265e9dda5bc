"""Command-line pieces shared by the live (LSL) options of calibrate, stiffness and semg-stream."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

import numpy as np

from app.cli.options import warn_no_effect
from app.errors import InvalidParameterError

if TYPE_CHECKING:
    from app.semg import CalibrationResult

__all__ = [
    "add_scope_option",
    "add_stream_options",
    "calibrate_from_stream",
    "capture_protocol",
    "check_source",
    "stiffness_from_stream",
    "use_scope",
]


def add_scope_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--lsl-scope",
        metavar="SCOPE",
        help="where LSL discovery looks: machine (default: this computer only), link, site, organization, "
        "global, or the path of an lsl_api.cfg",
    )


def add_stream_options(parser: argparse.ArgumentParser) -> None:
    """``--stream SELECTOR``, ``--channels`` and ``--lsl-scope`` on a subcommand that also reads files."""
    parser.add_argument(
        "--stream",
        metavar="SELECTOR",
        help="use a live LSL stream instead of a file: type=EMG, name=NAME or source_id=ID (joined by commas)",
    )
    parser.add_argument(
        "--channels", metavar="LIST", help="with --stream: channel numbers to use from 1, e.g. 1-8 (default all)"
    )
    add_scope_option(parser)


def use_scope(args: argparse.Namespace) -> None:
    """Fix the LSL scope from ``--lsl-scope`` before anything touches LSL."""
    from app.lsl import set_scope

    set_scope(args.lsl_scope or "machine")


def _connect(args: argparse.Namespace, calibration=None, listeners=()):
    use_scope(args)
    from app.lsl import LiveConfig, LiveSemg, StreamSelector, parse_channels

    mains = {"mains_hz": args.mains} if getattr(args, "mains", None) is not None else {}  # else the declared default
    config = LiveConfig(channels=parse_channels(args.channels), **mains)
    live = LiveSemg(StreamSelector.parse(args.stream), calibration, config, listeners)
    print(f"connected to {live.stream.label()} on {live.stream.hostname}", file=sys.stderr, flush=True)
    return live


def calibrate_from_stream(args: argparse.Namespace) -> CalibrationResult:
    """``calibrate --stream``: the guided capture, prompted in the terminal."""
    from app.lsl import MvcCapture

    protocol = capture_protocol(args)  # refused before connecting
    live = _connect(args)
    try:

        def show(prompt) -> None:
            end = "\n" if prompt.phase == "done" or prompt.seconds_left <= 1 else ""
            print(f"\r{prompt.message:<60}", end=end, file=sys.stderr, flush=True)

        return MvcCapture(live, protocol, on_prompt=show).run()
    finally:
        live.close()


def capture_protocol(args: argparse.Namespace):
    """The guided capture's timing from ``--contractions``, ``--lead-in-s``, ... (each absent: its default)."""
    from app.lsl.capture import CaptureProtocol
    from app.parameters import from_mapping

    return from_mapping(CaptureProtocol, vars(args))


def stiffness_from_stream(args: argparse.Namespace, calibration, write_text, table_csv) -> None:
    """``stiffness --stream``: the live stiffness for ``--duration`` s, ``t`` on the LSL clock."""
    from app.semg import stiffness_at
    from app.splines import sample_times

    if args.duration is None:
        raise InvalidParameterError("stiffness --stream needs --duration S (how long to record)")
    chunks: list[tuple[np.ndarray, np.ndarray]] = []
    live = _connect(args, calibration, (lambda t, sigma, env: chunks.append((t.copy(), sigma.copy())),))
    try:
        if not live.wait_for(-math.inf, 5.0):
            raise InvalidParameterError(f"stream {live.stream.name!r} sent no data within 5 s: is it streaming?")
        t_first = chunks[0][0][0]
        print(f"recording {args.duration:g} s of live stiffness...", file=sys.stderr, flush=True)
        while not live.wait_for(t_first + args.duration, 1.0):
            status = live.status()
            if status.state != "connected":
                print(f"\r{status.state}: {status.message:<70}", end="", file=sys.stderr, flush=True)
    finally:
        live.close()
    t = np.concatenate([c[0] for c in chunks])
    sigma = np.concatenate([c[1] for c in chunks])
    keep = t <= t_first + args.duration
    t, sigma = t[keep], sigma[keep]
    if args.rate:
        times = sample_times(t[0], t[-1] - t[0], args.rate)
        inside_gap = np.zeros(len(times), dtype=bool)
        for gap in live.gaps():  # a gap stays a gap: no stiffness is made up inside it
            inside_gap |= (times > gap.t_before) & (times < gap.t_after)
        times = times[~inside_gap]
        sigma, t = stiffness_at(t, sigma, times), times
    write_text(args.out, table_csv({"t": t, "sigma": sigma}))
    gaps = len(live.gaps())
    print(f"{len(t)} stiffness samples on the LSL clock, mean {sigma.mean():.3f}, max {sigma.max():.3f}, {gaps} gap(s)")


def check_source(args: argparse.Namespace) -> str:
    """``"file"`` or ``"stream"``: exactly one of SEMG.csv and --stream must be given."""
    if (args.semg is None) == (args.stream is None):
        raise InvalidParameterError(
            f"{args.command} reads an sEMG recording or a live stream: give SEMG.csv or --stream SELECTOR "
            "(e.g. --stream type=EMG), not both or neither"
        )
    if args.stream is None and args.channels is not None:
        raise InvalidParameterError("--channels picks channels of a --stream; a file uses all its channels")
    source = "stream" if args.stream is not None else "file"
    _warn_unused_source_options(args, source)
    return source


def _warn_unused_source_options(args: argparse.Namespace, source: str) -> None:
    """Warn of the options of the other source: the live ones with a file, the file ones with --stream."""
    if source == "file":
        use_stream = "give --stream SELECTOR instead of SEMG.csv to use a live stream"
        if getattr(args, "duration", None) is not None:
            warn_no_effect(
                f"--duration {args.duration:g}",
                f"it says how long to record a live --stream, and the recording {args.semg} is used whole",
                use_stream,
            )
        from app.lsl.capture import CaptureProtocol
        from app.parameters import specs

        capture = [s.flag for s in specs(CaptureProtocol) if getattr(args, s.name, None) is not None]
        if capture:
            warn_no_effect(capture, "they time the guided capture of a live --stream", use_stream)
        if args.lsl_scope is not None:
            warn_no_effect(
                f"--lsl-scope {args.lsl_scope}",
                "it says where to look for a live --stream, and none is used",
                use_stream,
            )
        return
    use_file = "it applies to a recording (SEMG.csv instead of --stream)"
    if args.semg_rate is not None:
        warn_no_effect(
            f"--semg-rate {args.semg_rate:g}", "a live stream's samples come at the stream's own rate", use_file
        )
    if getattr(args, "semg_alignment", None) is not None:
        warn_no_effect(
            f"--semg-alignment {args.semg_alignment}",
            "a live stream's RMS window always ends at the newest sample (causal)",
            use_file,
        )
