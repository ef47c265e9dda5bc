"""``reproduce``: both papers' tables and figures, ours next to the paper's (docs/reproduction/)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub) -> None:
    """Add the reproduce subcommand."""
    parser = sub.add_parser(
        "reproduce",
        help="reproduce both papers' tables and figures into an HTML report",
        description="Run every experiment of papers 000 and 001 that a simulation can address, from the "
        "shipped samples and the built-in guidance scenarios, and write DIR/index.html (self-contained, "
        "opens offline) and DIR/results.json: each table's numbers next to the paper's, each claim's "
        "verdict with one sentence of why. results.json records the commit and a digest of every file the run "
        "read. A full run takes a few minutes; --quick under a minute.",
    )
    parser.add_argument("--out", default="reproduction", metavar="DIR", help="output folder (default: reproduction)")
    parser.add_argument("--quick", action="store_true", help="a reduced run: shorter simulations, one simulated user")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run the reproduction and print where the report is and how the claims fared."""
    from pathlib import Path

    from app.reproduce import reproduce

    results = reproduce(args.out, quick=args.quick)
    verdicts = [claim["verdict"] for claim in results["claims"]]
    print(
        f"{Path(args.out) / 'index.html'}: {verdicts.count('reproduced')} claims reproduced, "
        f"{verdicts.count('partly')} partly, {verdicts.count('not reproduced')} not reproduced, "
        f"{verdicts.count('not testable in simulation')} not testable in simulation "
        f"({results['runtime_s']:.0f} s)"
    )
