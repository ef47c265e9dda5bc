"""``robot-sim``: franka-sim with the studio's Panda on this machine, for ``execute --robot``."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub) -> None:
    """Add the robot-sim subcommand."""
    cmd = sub.add_parser(
        "robot-sim",
        help="start franka-sim (a libfranka-protocol robot on MuJoCo) with the studio's Panda",
        description="Starts franka-sim with the studio's Panda (its MJCF and a libfranka URDF written from the "
        "project's model, nothing downloaded), listening on 127.0.0.1 and enforcing the FCI's motion limits, "
        "and prints the host for `execute --robot`. franka-sim is installed once into its own environment "
        "(it pins its own numpy and MuJoCo). Stop it with Ctrl+C.",
    )
    cmd.add_argument("--folder", default=None, help="where to write the robot's files (default: a temporary folder)")
    cmd.add_argument(
        "--no-enforce-limits", action="store_true", help="log motion-limit violations instead of aborting the motion"
    )
    cmd.add_argument("--install-only", action="store_true", help="install franka-sim's environment, then exit")
    cmd.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Start the simulated robot and wait until Ctrl+C."""
    import tempfile
    import time
    from pathlib import Path

    from app.robot.robot_sim import RobotSim, franka_sim_python

    if args.install_only:
        print(f"franka-sim: {franka_sim_python()}")
        return
    with tempfile.TemporaryDirectory(prefix="robot-sim-") as scratch:
        sim = RobotSim(Path(args.folder or scratch), enforce_limits=not args.no_enforce_limits)
        with sim:
            print(f"franka-sim runs the studio's Panda: use --robot {sim.host} (Ctrl+C stops it)", flush=True)
            try:
                while sim.running:
                    time.sleep(0.5)
            except KeyboardInterrupt:
                pass
        if not sim.running and sim.output:
            print("".join(sim.output[-5:]), end="")
