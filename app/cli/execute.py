"""``execute``: the raw and the optimized trajectory on the simulated Panda (paper 000 Table I), or
through libfranka on a Franka or franka-sim (``--robot HOST``)."""

from __future__ import annotations

import argparse
import sys

from app.cli.options import add_config_options, add_place_option

__all__ = ["register"]

EXECUTE_RATE_HZ = 1000.0  # the trajectories executed are sampled at the robot's control rate


def register(sub) -> None:
    """Add the execute subcommand."""
    from app.robot import ExportConfig

    exe = sub.add_parser(
        "execute",
        help="run a demonstration and its optimized trajectory on the simulated Panda, or on a Franka (--robot)",
        description="Inverse kinematics, then joint-space tracking at 1 kHz: in MuJoCo (the Panda's joint "
        "impedance controller), or with --robot HOST through libfranka (franky) on a Franka or the "
        "franka-sim of `robot-sim`. Reports the peak absolute tracking errors and torques per joint "
        "(paper 000 Table I); the raw demonstration runs at its own timing, the optimized trajectory "
        "under --time-law.",
    )
    exe.add_argument("demo", metavar="DEMO.csv", help="demonstration CSV")
    exe.add_argument("--report", metavar="REPORT.json", help="optimization report whose trajectory is also executed")
    exe.add_argument("--out", required=True, metavar="R.json", help="write the execution figures here")
    exe.add_argument(
        "--robot", metavar="HOST", help="run through libfranka on the Franka (or franka-sim) at HOST, e.g. 127.0.0.1"
    )
    exe.add_argument(
        "--allow-collisions",
        action="store_true",
        help="with --robot: run a trajectory even if its samples collide (refused by default)",
    )
    add_config_options(exe, ExportConfig)
    add_place_option(exe)
    exe.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Execute and write the Table I figures."""
    from app.errors import InvalidParameterError
    from app.io import read_demonstration, read_report_result, write_json
    from app.robot import PANDA_LIMITS, ExportConfig, PandaModel, execute_joint_trajectory, robot_trajectory
    from app.robot.kinematics import demonstration_joints

    export = ExportConfig.from_mapping(vars(args), rate_hz=EXECUTE_RATE_HZ)
    demo = read_demonstration(args.demo)
    model = PandaModel()
    trajectories = {"raw": (demo.t, demonstration_joints(model, demo, export.placement))}
    out: dict = {"placement": export.placement.to_dict()}
    if args.report:
        limits = PANDA_LIMITS
        if args.robot:  # the robot at the other end of libfranka 0.21 checks the FR3's joint limits
            from app.robot.franka import robot_limits

            limits = robot_limits()
        trajectory = robot_trajectory(read_report_result(args.report, demo), export, model, limits)
        if not trajectory.has_joints:
            raise InvalidParameterError(f"the optimized trajectory: {trajectory.first_unreachable.describe()}")
        trajectories["optimized"] = (trajectory.columns["t"], trajectory.joint_positions)
        out["time_law"] = trajectory.time_law.name.value
        out["limit_ratios"] = trajectory.ratios.as_dict()
        out["collisions"] = trajectory.collisions
        if out["collisions"] and args.robot and not args.allow_collisions:
            first = out["collisions"][0]
            raise InvalidParameterError(
                f"the optimized trajectory collides at t = {first['t']:.3f} s ({first['pair'][0]} with "
                f"{first['pair'][1]}): not sent to the robot; add --allow-collisions to run it anyway"
            )
    if args.robot:
        from app.robot.franka import execute_samples_on_robot, libfranka_version

        out |= {"robot": args.robot, "libfranka_version": libfranka_version()}
        for name, (t, q) in trajectories.items():
            out[name] = execute_samples_on_robot(args.robot, model, t, q).pav()
        out["errors"] = [f"{name}: {e}" for name in trajectories for e in out[name]["errors"]]
    else:
        for name, (t, q) in trajectories.items():
            log = execute_joint_trajectory(model, t, q)
            out[name] = log.pav() | {"duration_s": float(t[-1] - t[0])}
    if "optimized" in out:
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
    for error in out.get("errors", []):
        print(f"libfranka: {error}", file=sys.stderr)
