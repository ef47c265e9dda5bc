"""``guide``: simulated guidance along a virtual fixture (paper 001's experiments)."""

from __future__ import annotations

import argparse

from app.cli.options import add_parameter_option
from app.parameters import ParameterSpec

MAX_DURATION_S = 600.0  # 10 minutes at 1 kHz
DURATION = ParameterSpec(
    name="duration", default=None, help="length of the run", unit="s", low=0.0, low_open=True, high=MAX_DURATION_S
)
SEED = ParameterSpec(name="seed", default=0, help="seed of the simulated user's tremor", low=0)

__all__ = ["register"]


def register(sub) -> None:
    """Add the guide subcommand."""
    guide = sub.add_parser(
        "guide",
        help="simulated guidance along a virtual fixture (paper 001's experiments)",
        description="Run the center-reaching or target-following experiment of paper 001 with a "
        "simulated user, the admittance of eq. (17) and a phase law: gn (Gauss-Newton), lqt "
        "(minimum-jerk LQT) or vm (virtual mechanism).",
    )
    guide.add_argument("--scenario", required=True, choices=("center-reaching", "target-following"))
    guide.add_argument("--method", required=True, choices=("gn", "lqt", "vm"))
    guide.add_argument("--path", metavar="REPORT.json", help="use the optimized spline of this report as the fixture")
    guide.add_argument("--out", required=True, metavar="LOG.csv", help="write the time log here")
    guide.add_argument("--report", required=True, metavar="R.json", help="write the Table I figures here")
    add_parameter_option(
        guide,
        DURATION,
        metavar="S",
        default_text="default: the scenario's own, 12 s center reaching, 50 s target following",
    )
    add_parameter_option(guide, SEED, metavar="K", default=0)
    guide.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run the scenario and write its log and figures."""
    from app.fixture import ArcLengthPath, run_scenario
    from app.io import atomic_write_text, json_ready, read_report_spline, trajectory_csv, write_json

    path = None
    if args.path:
        path = ArcLengthPath.from_spline(_placed(read_report_spline(args.path), args.path))
    log, report, used = run_scenario(args.scenario, args.method, path, args.duration, seed=args.seed)
    report |= {"scenario": args.scenario, "method": args.method}
    # A figure that does not apply to this run (e.g. near the EDS, when the run never comes near one) is null.
    report = json_ready(report)
    atomic_write_text(args.out, trajectory_csv(log.columns()))
    write_json(args.report, report)
    print(
        f"{args.scenario} with {args.method}: mean error {report['mean_error_m'] * 100:.2f} cm, "
        f"max phase rate {report['max_phase_rate']:.3g} m/s, DSJ(s) {report['dsj_phase']:.3g}, "
        f"path {used.length:.3f} m, {report['duration_s']:.1f} s"
    )


def _placed(spline, report_path: str):
    """The report's spline at the placement its export used (a B-spline is placed with its control points)."""
    import json

    from app.io import read_text
    from app.robot import Placement
    from app.splines import BSpline

    placement = Placement.from_value(json.loads(read_text(report_path, "the report")).get("placement"))
    if placement.is_identity:
        return spline
    return BSpline(placement.points(spline.control_points), spline.degree)
