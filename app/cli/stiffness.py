"""``stiffness``: hand stiffness from an sEMG recording (paper 000 eq. 1)."""

from __future__ import annotations

import argparse

from app.cli._live import add_stream_options, check_source, stiffness_from_stream
from app.cli.options import SEMG_RATE, add_parameter_option
from app.parameters import ParameterSpec
from app.semg.filters import ALIGNMENTS

__all__ = ["DURATION", "register"]

DURATION = ParameterSpec(
    name="duration", default=None, help="with --stream: how long to record", unit="s", low=0.0, low_open=True
)


def register(sub) -> None:
    """Add the stiffness subcommand."""
    from app.splines import RATE

    stiff = sub.add_parser(
        "stiffness",
        help="hand stiffness from an sEMG recording or a live LSL stream",
        description="sigma = sum_i e_i / e_max (paper 000 eq. 1) after notch, high-pass and 200 ms RMS; from a "
        "recording, or live from an LSL stream with --stream and --duration (t on the LSL clock).",
    )
    stiff.add_argument("semg", nargs="?", metavar="SEMG.csv", help="sEMG recording")
    stiff.add_argument("--calibration", required=True, metavar="CAL.json", help="MVC calibration JSON")
    stiff.add_argument("--out", required=True, metavar="STIFF.csv", help="write t,sigma here")
    add_parameter_option(stiff, RATE, "output rate", metavar="HZ", dest="rate", default_text="default: the sEMG rate")
    add_parameter_option(stiff, SEMG_RATE, metavar="HZ")
    stiff.add_argument(
        "--semg-alignment",
        choices=ALIGNMENTS,
        help="of a recording: centred, the RMS window centred on each sample (no lag); causal, as a live stream "
        "sees it (centred; a live --stream is always causal)",
    )
    add_parameter_option(stiff, DURATION, metavar="S")
    add_stream_options(stiff)
    stiff.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Compute and write t, sigma."""
    from app.cli.semg_input import read_semg_file
    from app.io import atomic_write_text, read_calibration, trajectory_csv
    from app.semg import stiffness_at, stiffness_from_semg
    from app.splines import sample_times

    calibration = read_calibration(args.calibration)
    if check_source(args) == "stream":
        stiffness_from_stream(args, calibration, atomic_write_text, trajectory_csv)
        return
    recording = read_semg_file(args.semg, args.semg_rate)
    alignment = args.semg_alignment or "centred"
    sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration, alignment)
    t = recording.t
    if args.rate:
        times = sample_times(t[0], t[-1] - t[0], args.rate)
        sigma, t = stiffness_at(t, sigma, times), times
    atomic_write_text(args.out, trajectory_csv({"t": t, "sigma": sigma}))
    print(f"{len(t)} stiffness samples, mean {sigma.mean():.3f}, max {sigma.max():.3f}")
