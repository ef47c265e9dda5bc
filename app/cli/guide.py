"""``guide``: simulated guidance along a virtual fixture (paper 001's experiments)."""

from __future__ import annotations

import argparse
import dataclasses

from app.cli.options import add_parameter_option, given, warn_no_effect
from app.fixture.laws import PHASE_LAWS
from app.fixture.lqt import LqtConfig
from app.fixture.scenarios import SCENARIOS, TARGET_FOLLOWING_MAX_S, TARGET_SPEED, scenario_duration, scenario_lqt
from app.parameters import ParameterSpec, specs

MAX_DURATION_S = 600.0  # 10 minutes at 1 kHz
DURATION = ParameterSpec(
    name="duration", default=None, help="length of the run", unit="s", low=0.0, low_open=True, high=MAX_DURATION_S
)
SEED = ParameterSpec(name="seed", default=0, help="seed of the simulated user's tremor", low=0)
# The LQT's window and weights, declared once in LqtConfig; --horizon is the window T_W.
_LQT = {spec.name: spec for spec in specs(LqtConfig)}
LQT_OPTIONS = {
    "horizon": dataclasses.replace(_LQT["window"], key="horizon", flag="--horizon"),
    "c1": _LQT["c1"],
    "c2": _LQT["c2"],
    "c3": _LQT["c3"],
}

__all__ = ["LQT_OPTIONS", "register"]


def _per_scenario(field: str, describe) -> str:
    """'default: the scenario's, 47.8 center-reaching, 400 target-following, ...' from scenario_lqt."""
    values = ", ".join(f"{describe(name, field)} {_words(name)}" for name in SCENARIOS)
    return f"default: the scenario's, {values}"


def _words(scenario: str) -> str:
    # "still target", not "still-target": argparse wraps help lines at hyphens.
    return scenario.replace("-", " ")


def _lqt_value(scenario: str, field: str) -> str:
    return f"{getattr(scenario_lqt(scenario), field):g}"


def register(sub) -> None:
    """Add the guide subcommand."""
    guide = sub.add_parser(
        "guide",
        help="simulated guidance along a virtual fixture (paper 001's experiments)",
        description="Run the center-reaching, target-following or still-target experiment of paper 001 "
        "with a simulated user, the admittance of eq. (17) and a phase law: gn (Gauss-Newton), lqt "
        "(minimum-jerk LQT) or vm (virtual mechanism). still-target is the reaching simulation of "
        "Fig. 3: the user reaches a point on the curve and holds it still, and the report says how "
        "fast the phase settles on it (settle_time_s, velocity_min_over_peak).",
    )
    guide.add_argument("--scenario", required=True, choices=SCENARIOS)
    guide.add_argument("--method", required=True, choices=PHASE_LAWS)
    guide.add_argument("--path", metavar="REPORT.json", help="use the optimized spline of this report as the fixture")
    guide.add_argument("--out", required=True, metavar="LOG.csv", help="write the time log here")
    guide.add_argument("--report", required=True, metavar="R.json", help="write the Table I figures here")
    fixed = ", ".join(
        f"{scenario_duration(name):g} s {_words(name)}" for name in SCENARIOS if name != "target-following"
    )
    durations = (
        f"{fixed}, and for target following the time to travel the path at {TARGET_SPEED * 100:g} cm/s, "
        f"at most {TARGET_FOLLOWING_MAX_S:g} s"
    )
    add_parameter_option(guide, DURATION, metavar="S", default_text=f"default: the scenario's own, {durations}")
    add_parameter_option(guide, SEED, metavar="K", default=0)
    add_parameter_option(
        guide,
        LQT_OPTIONS["horizon"],
        help="lqt only: T_W, the receding window of Alg. 1, in control steps of 1 ms",
        metavar="STEPS",
        dest="horizon",
        default_text=_per_scenario("window", _lqt_value),
    )
    for name in ("c1", "c2", "c3"):
        add_parameter_option(
            guide,
            LQT_OPTIONS[name],
            help=f"lqt only: {LQT_OPTIONS[name].help.removeprefix('LQT ')}",
            metavar="C",
            default_text=_per_scenario(name, _lqt_value),
        )
    guide.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run the scenario and write its log and figures."""
    from app.fixture import ArcLengthPath, run_scenario
    from app.io import atomic_write_text, json_ready, read_report_spline, trajectory_csv, write_json

    overrides = {"window": args.horizon, "c1": args.c1, "c2": args.c2, "c3": args.c3}
    overrides = {key: value for key, value in overrides.items() if value is not None}
    if args.method != "lqt":
        warn_no_effect(
            given(args, "horizon", "c1", "c2", "c3"), f"--method {args.method} has no LQT", "use --method lqt"
        )
    lqt = dataclasses.replace(scenario_lqt(args.scenario), **overrides)  # LqtConfig checks the values
    path = None
    if args.path:
        path = ArcLengthPath.from_spline(_placed(read_report_spline(args.path), args.path))
    log, report, used = run_scenario(args.scenario, args.method, path, args.duration, seed=args.seed, lqt=lqt)
    report |= {"scenario": args.scenario, "method": args.method}
    # A figure that does not apply to this run (e.g. near the EDS, when the run never comes near one) is null.
    report = json_ready(report)
    atomic_write_text(args.out, trajectory_csv(log.columns()))
    write_json(args.report, report)
    lqt_text = f", T_W {lqt.window}, c1 {lqt.c1:g}, c2 {lqt.c2:g}, c3 {lqt.c3:g}" if args.method == "lqt" else ""
    settle = ""
    if args.scenario == "still-target":
        seconds = report["settle_time_s"]
        settle = (
            f", settles within 1 mm in {seconds:.3f} s" if seconds is not None else ", does not settle within 1 mm"
        ) + f", min/peak phase velocity {report['velocity_min_over_peak']:.3f}"
    print(
        f"{args.scenario} with {args.method}{lqt_text}: mean error {report['mean_error_m'] * 100:.2f} cm, "
        f"max phase rate {report['max_phase_rate']:.3g} m/s, DSJ(s) {report['dsj_phase']:.3g}{settle}, "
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
