"""The robot's own stack (issue 21): exports through libfranka (franky) against franka-sim, collisions.

    python bench/bench_franky.py [--quick]

Starts ``robot-sim`` (franka-sim with the studio's Panda, on 127.0.0.1; libfranka's port must be
free) and prints, for both samples and a figure eight with orientation (tests/paths.py, seed 11):
- every re-timed export (scaled, time-optimal, constant-speed, within the limits of a robot on
  libfranka 0.21) run through franky: libfranka errors (goal 0), the worst joint's PAV tracking error
  (goal <= 5 mrad for scaled), next to the built-in simulation's on the same trajectory;
- Table I through libfranka next to the built-in simulation's: raw (the demonstration at its own
  timing) vs optimized (scaled);
- the collision check of the 6,000-sample export (goal <= 0.3 s), next to the whole export's time.
Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.io import read_demonstration  # noqa: E402
from app.robot import ExportConfig, PandaModel, execute_joint_trajectory, robot_trajectory  # noqa: E402
from app.robot.franka import (  # noqa: E402
    execute_on_robot,
    execute_samples_on_robot,
    libfranka_version,
    robot_limits,
)
from app.robot.kinematics import demonstration_joints  # noqa: E402
from app.robot.placed_path import joint_path, shared_collision_checker  # noqa: E402
from app.robot.robot_sim import RobotSim  # noqa: E402
from app.splines import optimize_demonstration  # noqa: E402
from tests.paths import random_demonstration  # noqa: E402

LAWS = ("scaled", "time-optimal", "constant-speed")


def _mrad(values) -> str:
    return " ".join(f"{v * 1e3:6.2f}" for v in values)


def collisions(model: PandaModel, result) -> None:
    print("\nCollision check of an export (the Panda with itself and the table z = 0)")
    path = joint_path(result, ExportConfig().placement, model=model)
    checker = shared_collision_checker(model)
    start = time.perf_counter()
    checker.first_collision(path.ik.q)
    check = time.perf_counter() - start
    start = time.perf_counter()
    robot_trajectory(result, ExportConfig(time_law="scaled"), model)
    whole = time.perf_counter() - start
    samples = result.demonstration.n_samples
    print(f"  {samples} samples, {len(path.u)} grid poses: {check:.3f} s (goal <= 0.3 s); whole export {whole:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the figure eight only")
    parser.add_argument("--part", choices=("all", "exports", "table"), default="all", help="what to run")
    args = parser.parse_args()
    model = PandaModel()
    demos = {"figure-eight": random_demonstration(11, oriented=True, kind="figure-eight")}
    if not args.quick:
        for name in ("obstacle_course_synthetic", "tilted_welding_synthetic"):
            demos[name] = read_demonstration(ROOT / "recordings" / f"{name}.csv")
    results = {name: optimize_demonstration(demo) for name, demo in demos.items()}
    if "obstacle_course_synthetic" in results and args.part != "table":
        collisions(model, results["obstacle_course_synthetic"])
    limits = robot_limits()
    with tempfile.TemporaryDirectory() as folder, RobotSim(Path(folder)) as sim:
        print(f"\nThrough libfranka {libfranka_version()} (franky) against franka-sim at {sim.host}")
        print("  export                            errors  PAV error, worst joint [mrad]: libfranka / built-in")
        for name, result in results.items() if args.part != "table" else ():
            for law in LAWS:
                trajectory = robot_trajectory(result, ExportConfig(time_law=law, rate_hz=1000.0), model, limits)
                t, q = trajectory.columns["t"], trajectory.joint_positions
                run = execute_on_robot(sim.host, t, q, trajectory.joint_velocities)
                built_in = execute_joint_trajectory(model, t, q).pav()
                goal = " (goal <= 5)" if law == "scaled" else ""
                print(
                    f"  {name[:18]:18s} {law:14s} {len(run.errors):3d}     "
                    f"{np.max(np.abs(run.tracking_error)) * 1e3:7.2f}{goal} / "
                    f"{max(built_in['pav_tracking_error']) * 1e3:.2f}  ({trajectory.duration:.1f} s)"
                )
                for error in run.errors:
                    print(f"      {error.splitlines()[0]}")
        print("\nTable I through libfranka (franka-sim) next to the built-in simulation: raw vs optimized (scaled)")
        for name, result in results.items() if args.part != "exports" else ():
            demo = result.demonstration
            raw_q = demonstration_joints(model, demo)
            scaled = robot_trajectory(result, ExportConfig(time_law="scaled", rate_hz=1000.0), model, limits)
            runs = {
                "raw": (demo.t, raw_q),
                "optimized": (scaled.columns["t"], scaled.joint_positions),
            }
            print(f"  {name}")
            for part, (t, q) in runs.items():
                robot = execute_samples_on_robot(sim.host, model, t, q)
                built_in = execute_joint_trajectory(model, t, q).pav()
                figures = robot.pav()
                note = f"  ({len(robot.errors)} libfranka errors)" if robot.errors else ""
                print(f"    {part:9s} PAV error [mrad] libfranka {_mrad(figures['pav_tracking_error'])}{note}")
                print(f"    {'':9s}                  built-in  {_mrad(built_in['pav_tracking_error'])}")
                print(f"    {'':9s} PAV torque [N m] libfranka " + " ".join(f"{v:6.2f}" for v in figures["pav_torque"]))
                print(
                    f"    {'':9s}                  built-in  " + " ".join(f"{v:6.2f}" for v in built_in["pav_torque"])
                )


if __name__ == "__main__":
    main()
