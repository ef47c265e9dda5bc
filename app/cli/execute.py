"""``execute``: the raw and the optimized trajectory on the simulated Panda (paper 000 Table I)."""

from __future__ import annotations

import argparse

import numpy as np

from app.cli.options import add_place_option

__all__ = ["register"]


def register(sub) -> None:
    """Add the execute subcommand."""
    exe = sub.add_parser(
        "execute",
        help="run a demonstration and its optimized trajectory on the simulated Panda",
        description="Inverse kinematics, then joint-space tracking in MuJoCo at 1 kHz; reports the peak "
        "absolute tracking errors and torques per joint (paper 000 Table I).",
    )
    exe.add_argument("demo", metavar="DEMO.csv", help="demonstration CSV")
    exe.add_argument("--report", metavar="REPORT.json", help="optimization report whose trajectory is also executed")
    exe.add_argument("--out", required=True, metavar="R.json", help="write the execution figures here")
    add_place_option(exe)
    exe.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Execute and write the Table I figures."""
    from app.io import read_demonstration, report_trajectory, write_json
    from app.robot import PandaModel, Placement, execute_tool_trajectory

    placement = Placement.parse(args.place)
    demo = read_demonstration(args.demo)
    model = PandaModel()

    def placed(positions, quaternions):
        if quaternions is None:
            return placement.points(positions), None
        return placement.points(positions), placement.quaternions(quaternions)

    raw, _ = execute_tool_trajectory(model, demo.t, *placed(demo.position, demo.quaternion))
    out = {"raw": raw.pav(), "placement": placement.to_dict()}
    if args.report:
        columns = report_trajectory(args.report, demo)
        quaternions = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
        positions = np.c_[columns["x"], columns["y"], columns["z"]]
        optimized, _ = execute_tool_trajectory(model, demo.t, *placed(positions, quaternions))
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
