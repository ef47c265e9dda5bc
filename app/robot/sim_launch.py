"""Start franka-sim's libfranka-protocol server on one address (run by franka-sim's own Python).

franka-sim pins numpy and MuJoCo versions of its own, so it lives in a virtual environment of its
own (app.robot.robot_sim makes it) and this file is run there: it imports nothing of the
project. Its command line tool binds every interface; this one binds the address it is given
(127.0.0.1 by default), so the simulated robot stays on this machine.

Usage: python sim_launch.py --mjcf PANDA.xml --urdf PANDA.urdf [--host 127.0.0.1] [--no-enforce]
"""

import argparse
import logging
import os
import sys


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mjcf", required=True, help="the arm's MJCF (franka-sim's $FR3_MJCF)")
    parser.add_argument("--urdf", required=True, help="the URDF served to libfranka")
    parser.add_argument("--host", default="127.0.0.1", help="the address to listen on")
    parser.add_argument("--no-enforce", action="store_true", help="log motion-limit violations without aborting")
    args = parser.parse_args()
    os.environ["FR3_MJCF"] = args.mjcf  # read when the physics starts: never downloaded
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    from franka_sim import FrankaSimServer

    server = FrankaSimServer(
        host=args.host,
        urdf_path=args.urdf,
        enable_gripper=False,
        physics="mujoco",
        enforce_comm_constraints=False,
        enforce_motion_limits=not args.no_enforce,
    )
    print(f"franka-sim listening on {args.host}", flush=True)
    try:
        server.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    sys.exit(0)


if __name__ == "__main__":
    main()
