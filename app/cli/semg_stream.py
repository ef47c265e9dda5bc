"""``python -m app semg-stream SEMG.csv``: an sEMG file streamed as an LSL outlet, as an armband would."""

from __future__ import annotations

import argparse
import signal
import threading

from app.cli._live import add_scope_option, use_scope
from app.cli.options import SEMG_RATE, add_parameter_option

__all__ = ["register"]

NAME = "semg-stream"


def register(subparsers) -> None:
    from app.lsl.outlet import STREAM_RATE

    parser = subparsers.add_parser(
        NAME,
        help="stream an sEMG file as an LSL outlet in real time (live mode without hardware)",
        description="Stream an sEMG recording (t, ch1..chN) sampled at >= 500 Hz as an LSL outlet of type EMG in "
        "real time, on this machine only unless --lsl-scope says otherwise. Ctrl-C stops.",
    )
    parser.add_argument("semg", metavar="SEMG.csv", help="sEMG recording (t, ch1..chN), sampled at >= 500 Hz")
    parser.add_argument("--loop", action="store_true", help="start again at the end (until Ctrl-C)")
    add_parameter_option(parser, STREAM_RATE, metavar="HZ")
    parser.add_argument("--name", default="SemgFile", metavar="NAME", help="the stream's name and source id")
    add_parameter_option(parser, SEMG_RATE, metavar="HZ")
    add_scope_option(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())  # `kill` ends it as cleanly as Ctrl-C
    use_scope(args)
    from app.cli.semg_input import read_semg_file
    from app.lsl import check_stream_rate, stream_file

    recording = read_semg_file(args.semg, args.semg_rate)
    rate = check_stream_rate(recording.rate_hz, args.rate, args.semg)
    duration = recording.signal.shape[0] / rate
    again = ", looping" if args.loop else ""
    print(
        f"streaming {args.name!r}: type EMG, {recording.signal.shape[1]} channels at {rate:g} Hz, "
        f"{duration:.1f} s{again}; Ctrl-C stops",
        flush=True,
    )
    try:
        pushed = stream_file(
            recording.t, recording.signal, args.rate, args.loop, args.name, recording.channel_names, stop
        )
    except KeyboardInterrupt:
        print("stopped")
        return
    print(f"{'stopped' if stop.is_set() else 'done'}: {pushed} samples streamed")
