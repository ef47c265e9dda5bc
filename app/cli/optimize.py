"""``optimize``: the constrained smoothing B-spline of a demonstration (paper 000 Alg. 1)."""

from __future__ import annotations

import argparse

from app.cli.options import SEMG_RATE, add_config_options, add_parameter_option, add_place_option, given, warn_no_effect

__all__ = ["register"]


def register(sub) -> None:
    """Add the optimize subcommand."""
    from app.robot import ExportConfig
    from app.splines import RATE, OptimizationConfig

    opt = sub.add_parser(
        "optimize",
        help="constrained smoothing B-spline of a demonstration",
        description="Find the minimum-N approximating spline, then the constrained smoothing "
        "B-spline inside every sample's tolerance (paper 000 Alg. 1).",
    )
    opt.add_argument("demo", metavar="DEMO.csv", help="demonstration CSV (t,x,y,z[,qw,qx,qy,qz][,stiffness|tolerance])")
    opt.add_argument("--semg", metavar="SEMG.csv", help="sEMG recording giving the stiffness (with --calibration)")
    opt.add_argument("--calibration", metavar="CAL.json", help="MVC calibration JSON for --semg")
    add_parameter_option(opt, SEMG_RATE, metavar="HZ")
    add_config_options(opt, OptimizationConfig)
    opt.add_argument(
        "--out",
        metavar="TRAJ.csv|TRAJ.mcap",
        help="write the robot-ready trajectory here: CSV, or ROS 2 MCAP (JointTrajectory + Path) for a .mcap name",
    )
    add_parameter_option(
        opt,
        RATE,
        "sample the trajectory at this rate",
        metavar="HZ",
        dest="rate",
        default_text="default: the demonstration's times, or its mean rate under another time law",
    )
    opt.add_argument("--report", metavar="REPORT.json", help="write the optimization report JSON here")
    opt.add_argument("--no-joints", action="store_true", help="leave out the q1..q7 columns (skips inverse kinematics)")
    add_config_options(opt, ExportConfig)
    add_place_option(opt)
    opt.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Optimize, then write the robot-ready trajectory and the report."""
    import sys
    from pathlib import Path

    from app.cli.semg_input import with_semg_stiffness
    from app.io import atomic_write_bytes, atomic_write_text, read_demonstration, trajectory_csv, write_json
    from app.robot import ExportConfig, robot_trajectory
    from app.splines import OptimizationConfig, optimize_demonstration

    config = OptimizationConfig.from_mapping(vars(args))
    export = ExportConfig.from_mapping(vars(args), rate_hz=args.rate, joints=not args.no_joints)
    _warn_unused_export_options(args, export)
    if not (args.semg or args.calibration):
        warn_no_effect(
            given(args, "semg_alignment", "semg_rate"),
            "there is no sEMG recording (--semg) to take the stiffness from",
            "add --semg SEMG.csv --calibration CAL.json to use one",
        )
    demo = read_demonstration(args.demo)
    if args.semg or args.calibration:
        demo = with_semg_stiffness(demo, args)
    if demo.stiffness_source != "uniform":
        warn_no_effect(
            given(args, "uniform_stiffness"),
            f"the stiffness comes from {'--semg' if args.semg else 'the ' + demo.stiffness_source + ' column'}",
            "it applies to a plain t,x,y,z demonstration",
        )
    result = optimize_demonstration(demo, config)
    report = result.report()
    trajectory = None
    if args.out or args.report:
        trajectory = robot_trajectory(result, export)
        report |= trajectory.report()
    if args.out:
        if Path(args.out).suffix.lower() == ".mcap":
            from app.io import trajectory_mcap

            data = trajectory_mcap(
                trajectory.columns, trajectory.joint_velocities, trajectory.joint_accelerations, trajectory.report()
            )
            atomic_write_bytes(args.out, data)
        else:
            atomic_write_text(args.out, trajectory_csv(trajectory.columns))
    if args.report:
        write_json(args.report, report)
    pos = result.position
    print(
        f"{demo.n_samples} samples, N + 1 = {pos.spline.n_control_points} control points, "
        f"J1 = {pos.J1:.4g}, J2 = {pos.J2:.4g}, max deviation/rho = {pos.max_violation_ratio:.6f}, "
        f"search {pos.search_seconds * 1e3:.0f} ms, solve {pos.solve_seconds * 1e3:.0f} ms"
    )
    if trajectory is not None:
        ratios = trajectory.ratios.as_dict()
        shown = ", ".join(f"{k} {v:.2f}" for k, v in ratios.items() if v is not None)
        print(f"time law {trajectory.time_law.name.value}: {trajectory.duration:.2f} s; limit ratios {shown}")
        if trajectory.ratios.exceeded:
            print(
                f"warning: the Panda's limits are exceeded ({', '.join(trajectory.ratios.exceeded)}); "
                "use --time-law scaled, time-optimal or constant-speed",
                file=sys.stderr,
            )
        for hit in trajectory.collisions:
            print(
                f"warning: the Panda collides at sample {hit['index']} (t = {hit['t']:.3f} s): "
                f"{hit['pair'][0]} with {hit['pair'][1]}; move the path with --place",
                file=sys.stderr,
            )
        if trajectory.first_unreachable is not None:
            print(
                f"warning: {trajectory.first_unreachable.describe()}; the trajectory has no joint columns "
                "(move it with --place)",
                file=sys.stderr,
            )


def _warn_unused_export_options(args: argparse.Namespace, export) -> None:
    """Warn of export options that change nothing: no export asked for, or --speed under another time law."""
    from app.robot import TimeLawName

    if not (args.out or args.report):
        warn_no_effect(
            given(args, "rate", "time_law", "speed", "no_joints", "place"),
            "nothing is exported",
            "add --out TRAJ.csv (or --report REPORT.json) to export the trajectory",
        )
    elif args.speed is not None and export.time_law is not TimeLawName.CONSTANT_SPEED:
        warn_no_effect(
            f"--speed {args.speed:g}",
            f"it is the tool speed of the constant-speed time law, and the time law is {export.time_law.value}",
            "add --time-law constant-speed to move at that speed",
        )
