"""The command line: ``python -m app SUBCOMMAND`` (shared/CONTRACT.md)."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from app.errors import TeachingError

__all__ = ["main"]


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 0")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app",
        description="Programming by demonstration with an sEMG accuracy channel (paper 000, 001).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    opt = sub.add_parser(
        "optimize",
        help="constrained smoothing B-spline of a demonstration",
        description="Find the minimum-N approximating spline, then the constrained smoothing "
        "B-spline inside every sample's tolerance (paper 000 Alg. 1).",
    )
    opt.add_argument("demo", metavar="DEMO.csv", help="demonstration CSV (t,x,y,z[,qw,qx,qy,qz][,stiffness|tolerance])")
    opt.add_argument("--semg", metavar="SEMG.csv", help="sEMG recording giving the stiffness (with --calibration)")
    opt.add_argument("--calibration", metavar="CAL.json", help="MVC calibration JSON for --semg")
    opt.add_argument(
        "--rho-min", type=_positive_float, default=0.005, metavar="M", help="tolerance at full stiffness [m] (0.005)"
    )
    opt.add_argument(
        "--rho-max", type=_positive_float, default=0.025, metavar="M", help="tolerance of a relaxed hand [m] (0.025)"
    )
    opt.add_argument(
        "--rho-min-rot",
        type=_positive_float,
        default=float(np.deg2rad(0.1)),
        metavar="RAD",
        help="orientation tolerance at full stiffness [rad] (0.1 deg)",
    )
    opt.add_argument(
        "--rho-max-rot",
        type=_positive_float,
        default=float(np.deg2rad(1.0)),
        metavar="RAD",
        help="orientation tolerance of a relaxed hand [rad] (1 deg)",
    )
    opt.add_argument(
        "--lambda",
        dest="lam",
        type=_nonnegative_float,
        default=1e-5,
        metavar="L",
        help="smoothing weight lambda (1e-5)",
    )
    opt.add_argument(
        "--constraint", default="cylinder", metavar="box|ball|cylinder", help="position constraint (cylinder)"
    )
    opt.add_argument("--out", metavar="TRAJ.csv", help="write the optimized trajectory CSV here")
    opt.add_argument(
        "--rate",
        type=_positive_float,
        metavar="HZ",
        help="sample the trajectory at this rate (default: the demonstration's times)",
    )
    opt.add_argument("--report", metavar="REPORT.json", help="write the optimization report JSON here")
    opt.add_argument(
        "--time-budget",
        dest="time_budget_s",
        type=_positive_float,
        default=60.0,
        metavar="S",
        help="give up after this many seconds (60)",
    )
    opt.add_argument("--semg-rate", type=_positive_float, metavar="HZ", help="rate of an sEMG file without a t column")
    opt.add_argument("--no-joints", action="store_true", help="leave out the q1..q7 columns (skips inverse kinematics)")
    opt.set_defaults(handler=_optimize)

    exe = sub.add_parser(
        "execute",
        help="run a demonstration and its optimized trajectory on the simulated Panda",
        description="Inverse kinematics, then joint-space tracking in MuJoCo at 1 kHz; reports the peak "
        "absolute tracking errors and torques per joint (paper 000 Table I).",
    )
    exe.add_argument("demo", metavar="DEMO.csv", help="demonstration CSV")
    exe.add_argument("--report", metavar="REPORT.json", help="optimization report whose trajectory is also executed")
    exe.add_argument("--out", required=True, metavar="R.json", help="write the execution figures here")
    exe.set_defaults(handler=_execute)

    cal = sub.add_parser(
        "calibrate",
        help="MVC calibration from an sEMG recording",
        description="Detect the maximum voluntary contractions (three expected) and compute e_max (paper 000 eq. 2).",
    )
    cal.add_argument("semg", metavar="SEMG.csv", help="sEMG recording (t, ch1..chN; header and t column optional)")
    cal.add_argument("--out", required=True, metavar="CAL.json", help="write the calibration JSON here")
    cal.add_argument("--semg-rate", type=_positive_float, metavar="HZ", help="rate of a file without a t column")
    cal.add_argument("--mains", type=float, choices=(50.0, 60.0), default=50.0, help="mains frequency to notch (50)")
    cal.set_defaults(handler=_calibrate)

    stiff = sub.add_parser(
        "stiffness",
        help="hand stiffness from an sEMG recording",
        description="sigma = sum_i e_i / e_max (paper 000 eq. 1) after notch, high-pass and 200 ms RMS.",
    )
    stiff.add_argument("semg", metavar="SEMG.csv", help="sEMG recording")
    stiff.add_argument("--calibration", required=True, metavar="CAL.json", help="MVC calibration JSON")
    stiff.add_argument("--out", required=True, metavar="STIFF.csv", help="write t,sigma here")
    stiff.add_argument("--rate", type=_positive_float, metavar="HZ", help="output rate (default: the sEMG rate)")
    stiff.add_argument("--semg-rate", type=_positive_float, metavar="HZ", help="rate of a file without a t column")
    stiff.set_defaults(handler=_stiffness)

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
    guide.add_argument("--duration", type=_positive_float, metavar="S", help="length of the run [s]")
    guide.add_argument("--seed", type=int, default=0, help="seed of the simulated user's tremor")
    guide.set_defaults(handler=_guide)

    serve = sub.add_parser("serve", help="start the studio (the same as python server.py)", add_help=False)
    serve.add_argument("rest", nargs=argparse.REMAINDER)
    serve.set_defaults(handler=_serve)
    return parser


def _serve(args: argparse.Namespace) -> None:
    from app.server import main as serve_main

    code = serve_main(args.rest)
    if code:
        raise SystemExit(code)


def _guide(args: argparse.Namespace) -> None:
    from app.fixture import ArcLengthPath, run_scenario
    from app.io import atomic_write_text, read_report_spline, trajectory_csv, write_json

    path = ArcLengthPath.from_spline(read_report_spline(args.path)) if args.path else None
    log, report, used = run_scenario(args.scenario, args.method, path, args.duration, seed=args.seed)
    report |= {"scenario": args.scenario, "method": args.method}
    atomic_write_text(args.out, trajectory_csv(log.columns()))
    write_json(args.report, report)
    print(
        f"{args.scenario} with {args.method}: mean error {report['mean_error_m'] * 100:.2f} cm, "
        f"max phase rate {report['max_phase_rate']:.3g} m/s, DSJ(s) {report['dsj_phase']:.3g}, "
        f"path {used.length:.3f} m, {report['duration_s']:.1f} s"
    )


def _calibrate(args: argparse.Namespace) -> None:
    from app.semg import calibrate
    from app.io import read_semg, write_json

    recording = read_semg(args.semg, args.semg_rate)
    result = calibrate(recording.signal, recording.rate_hz, args.mains)
    write_json(args.out, result.calibration.to_dict())
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    windows = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in result.calibration.windows)
    print(f"e_max = {result.calibration.e_max:.6g} from {len(result.calibration.windows)} contractions ({windows})")


def _stiffness(args: argparse.Namespace) -> None:
    from app.semg import stiffness_at, stiffness_from_semg
    from app.io import atomic_write_text, read_calibration, read_semg, trajectory_csv

    recording = read_semg(args.semg, args.semg_rate)
    calibration = read_calibration(args.calibration)
    sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration)
    t = recording.t
    if args.rate:
        times = np.arange(t[0], t[-1] + 1e-12, 1.0 / args.rate)
        sigma, t = stiffness_at(t, sigma, times), times
    atomic_write_text(args.out, trajectory_csv({"t": t, "sigma": sigma}))
    print(f"{len(t)} stiffness samples, mean {sigma.mean():.3f}, max {sigma.max():.3f}")


def _optimize(args: argparse.Namespace) -> None:
    from app.splines import OptimizationConfig, optimize_demonstration
    from app.io import atomic_write_text, read_demonstration, trajectory_csv, write_json

    config = OptimizationConfig.from_mapping(vars(args))
    demo = read_demonstration(args.demo)
    if args.semg or args.calibration:
        demo = _with_semg_stiffness(demo, args)
    result = optimize_demonstration(demo, config)
    if args.out:
        times = None
        if args.rate:
            step = 1.0 / args.rate
            times = demo.t[0] + np.arange(0.0, demo.duration + 0.5 * step, step)
            times[-1] = min(times[-1], demo.t[-1])
        columns = result.sample(times)
        if not args.no_joints:
            from app.studio import joint_columns

            columns |= joint_columns(columns)
        atomic_write_text(args.out, trajectory_csv(columns))
    report = result.report()
    if args.report:
        write_json(args.report, report)
    pos = result.position
    print(
        f"{demo.n_samples} samples, N + 1 = {pos.spline.n_control_points} control points, "
        f"J1 = {pos.J1:.4g}, J2 = {pos.J2:.4g}, max deviation/rho = {pos.max_violation_ratio:.6f}, "
        f"search {pos.search_seconds * 1e3:.0f} ms, solve {pos.solve_seconds * 1e3:.0f} ms"
    )


def _execute(args: argparse.Namespace) -> None:
    from app.robot import PandaModel, execute_tool_trajectory
    from app.io import read_demonstration, report_trajectory, write_json

    demo = read_demonstration(args.demo)
    model = PandaModel()
    raw, _ = execute_tool_trajectory(model, demo.t, demo.position, demo.quaternion)
    out = {"raw": raw.pav()}
    if args.report:
        columns = report_trajectory(args.report, demo)
        quaternions = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
        optimized, _ = execute_tool_trajectory(
            model, demo.t, np.c_[columns["x"], columns["y"], columns["z"]], quaternions
        )
        out["optimized"] = optimized.pav()
        out["change_percent"] = {
            key: [
                100.0 * (b - a) / a if a > 0 else 0.0
                for a, b in zip(out["raw"][key], out["optimized"][key], strict=True)
            ]
            for key in ("pav_tracking_error", "pav_torque")
        }
    write_json(args.out, out)
    line = "raw: peak tracking error " + ", ".join(f"{v:.2e}" for v in out["raw"]["pav_tracking_error"]) + " rad"
    if "optimized" in out:
        line += "; optimized: " + ", ".join(f"{v:.2e}" for v in out["optimized"]["pav_tracking_error"]) + " rad"
    print(line)


def _with_semg_stiffness(demo, args: argparse.Namespace):
    from app.errors import InvalidParameterError
    from app.io import read_calibration, read_semg
    from app.semg import semg_stiffness_for_demonstration

    if not (args.semg and args.calibration):
        raise InvalidParameterError("--semg and --calibration go together: give both files")
    return semg_stiffness_for_demonstration(
        demo, read_semg(args.semg, args.semg_rate), read_calibration(args.calibration)
    )


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        args.handler(args)
    except TeachingError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {error.filename or ''}: {error.strerror}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
