"""``stiffness``: hand stiffness from an sEMG recording (paper 000 eq. 1)."""

from __future__ import annotations

import argparse

from app.cli._live import add_stream_options, check_source, stiffness_from_stream
from app.cli.options import positive_float
from app.semg.filters import ALIGNMENTS

__all__ = ["register"]


def register(sub) -> None:
    """Add the stiffness subcommand."""
    stiff = sub.add_parser(
        "stiffness",
        help="hand stiffness from an sEMG recording or a live LSL stream",
        description="sigma = sum_i e_i / e_max (paper 000 eq. 1) after notch, high-pass and 200 ms RMS; from a "
        "recording, or live from an LSL stream with --stream and --duration (t on the LSL clock).",
    )
    stiff.add_argument("semg", nargs="?", metavar="SEMG.csv", help="sEMG recording")
    stiff.add_argument("--calibration", required=True, metavar="CAL.json", help="MVC calibration JSON")
    stiff.add_argument("--out", required=True, metavar="STIFF.csv", help="write t,sigma here")
    stiff.add_argument("--rate", type=positive_float, metavar="HZ", help="output rate (default: the sEMG rate)")
    stiff.add_argument("--semg-rate", type=positive_float, metavar="HZ", help="rate of a file without a t column")
    stiff.add_argument(
        "--semg-alignment",
        choices=ALIGNMENTS,
        default="centred",
        help="of a recording: centred, the RMS window centred on each sample (no lag); causal, as a live stream "
        "sees it (centred; a live --stream is always causal)",
    )
    stiff.add_argument("--duration", type=positive_float, metavar="S", help="with --stream: how long to record [s]")
    add_stream_options(stiff)
    stiff.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Compute and write t, sigma."""
    from app.io import atomic_write_text, read_calibration, read_semg, trajectory_csv
    from app.semg import stiffness_at, stiffness_from_semg
    from app.splines import sample_times

    calibration = read_calibration(args.calibration)
    if check_source(args) == "stream":
        stiffness_from_stream(args, calibration, atomic_write_text, trajectory_csv)
        return
    recording = read_semg(args.semg, args.semg_rate)
    sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration, args.semg_alignment)
    t = recording.t
    if args.rate:
        times = sample_times(t[0], t[-1] - t[0], args.rate)
        sigma, t = stiffness_at(t, sigma, times), times
    atomic_write_text(args.out, trajectory_csv({"t": t, "sigma": sigma}))
    print(f"{len(t)} stiffness samples, mean {sigma.mean():.3f}, max {sigma.max():.3f}")
