"""``python -m app semg-stream SEMG.csv``: an sEMG file streamed as an LSL outlet, as an armband would."""

from __future__ import annotations

import argparse
import signal
import threading

from app.cli._live import add_scope_option, use_scope
from app.cli.options import positive_float

__all__ = ["register"]

NAME = "semg-stream"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        NAME,
        help="stream an sEMG file as an LSL outlet in real time (live mode without hardware)",
        description="Stream an sEMG recording (t, ch1..chN) as an LSL outlet of type EMG in real time, "
        "on this machine only unless --lsl-scope says otherwise. Ctrl-C stops.",
    )
    parser.add_argument("semg", metavar="SEMG.csv", help="sEMG recording (t, ch1..chN)")
    parser.add_argument("--loop", action="store_true", help="start again at the end (until Ctrl-C)")
    parser.add_argument(
        "--rate", type=positive_float, metavar="HZ", help="stream at this rate instead of the file's [Hz]"
    )
    parser.add_argument("--name", default="SemgFile", metavar="NAME", help="the stream's name and source id")
    parser.add_argument("--semg-rate", type=positive_float, metavar="HZ", help="rate of a file without a t column")
    add_scope_option(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())  # `kill` ends it as cleanly as Ctrl-C
    use_scope(args)
    from app.io import read_semg
    from app.lsl import stream_file

    recording = read_semg(args.semg, args.semg_rate)
    rate = args.rate or recording.rate_hz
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
