"""``stiffness``: hand stiffness from an sEMG recording (paper 000 eq. 1)."""

from __future__ import annotations

import argparse

from app.cli.options import positive_float

__all__ = ["register"]


def register(sub) -> None:
    """Add the stiffness subcommand."""
    stiff = sub.add_parser(
        "stiffness",
        help="hand stiffness from an sEMG recording",
        description="sigma = sum_i e_i / e_max (paper 000 eq. 1) after notch, high-pass and 200 ms RMS.",
    )
    stiff.add_argument("semg", metavar="SEMG.csv", help="sEMG recording")
    stiff.add_argument("--calibration", required=True, metavar="CAL.json", help="MVC calibration JSON")
    stiff.add_argument("--out", required=True, metavar="STIFF.csv", help="write t,sigma here")
    stiff.add_argument("--rate", type=positive_float, metavar="HZ", help="output rate (default: the sEMG rate)")
    stiff.add_argument("--semg-rate", type=positive_float, metavar="HZ", help="rate of a file without a t column")
    stiff.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Compute and write t, sigma."""
    from app.io import atomic_write_text, read_calibration, read_semg, trajectory_csv
    from app.semg import stiffness_at, stiffness_from_semg
    from app.splines import sample_times

    recording = read_semg(args.semg, args.semg_rate)
    calibration = read_calibration(args.calibration)
    sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration)
    t = recording.t
    if args.rate:
        times = sample_times(t[0], t[-1] - t[0], args.rate)
        sigma, t = stiffness_at(t, sigma, times), times
    atomic_write_text(args.out, trajectory_csv({"t": t, "sigma": sigma}))
    print(f"{len(t)} stiffness samples, mean {sigma.mean():.3f}, max {sigma.max():.3f}")
