"""``optimize``: the constrained smoothing B-spline of a demonstration (paper 000 Alg. 1)."""

from __future__ import annotations

import argparse

from app.cli.options import add_config_options, positive_float

__all__ = ["register"]


def register(sub) -> None:
    """Add the optimize subcommand."""
    from app.splines import OptimizationConfig

    opt = sub.add_parser(
        "optimize",
        help="constrained smoothing B-spline of a demonstration",
        description="Find the minimum-N approximating spline, then the constrained smoothing "
        "B-spline inside every sample's tolerance (paper 000 Alg. 1).",
    )
    opt.add_argument("demo", metavar="DEMO.csv", help="demonstration CSV (t,x,y,z[,qw,qx,qy,qz][,stiffness|tolerance])")
    opt.add_argument("--semg", metavar="SEMG.csv", help="sEMG recording giving the stiffness (with --calibration)")
    opt.add_argument("--calibration", metavar="CAL.json", help="MVC calibration JSON for --semg")
    opt.add_argument("--semg-rate", type=positive_float, metavar="HZ", help="rate of an sEMG file without a t column")
    add_config_options(opt, OptimizationConfig)
    opt.add_argument("--out", metavar="TRAJ.csv", help="write the optimized trajectory CSV here")
    opt.add_argument(
        "--rate",
        type=positive_float,
        metavar="HZ",
        help="sample the trajectory at this rate (default: the demonstration's times)",
    )
    opt.add_argument("--report", metavar="REPORT.json", help="write the optimization report JSON here")
    opt.add_argument("--no-joints", action="store_true", help="leave out the q1..q7 columns (skips inverse kinematics)")
    opt.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Optimize, then write the trajectory and the report."""
    from app.cli.semg_input import with_semg_stiffness
    from app.io import atomic_write_text, read_demonstration, trajectory_csv, write_json
    from app.splines import OptimizationConfig, optimize_demonstration, sample_times

    config = OptimizationConfig.from_mapping(vars(args))
    demo = read_demonstration(args.demo)
    if args.semg or args.calibration:
        demo = with_semg_stiffness(demo, args)
    result = optimize_demonstration(demo, config)
    if args.out:
        times = sample_times(demo.t[0], demo.duration, args.rate) if args.rate else None
        columns = result.sample(times)
        if not args.no_joints:
            from app.studio import joint_columns  # moves to app.robot with the robot-ready export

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
