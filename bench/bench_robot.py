"""Benchmark of the simulated Panda and of robot-ready trajectories (issues 4 and 11).

    python bench/bench_robot.py

Goals: the teaching loop >= 20x real time headless; IK of a 60 s trajectory at 100 Hz <= 0.3 s;
the time-optimal law for 6,000 samples <= 1 s; self-motion < 0.5 rad and no joint travelling more
than 10 % beyond a plain damped least-squares IK (the baseline, run in the same process); every
limit ratio <= 1 under every time law but ``demonstration``. Table I figures (peak absolute
tracking error and torque per joint, raw vs optimized) on both samples. Figures are printed,
never asserted.
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from app.io import read_demonstration
from app.robot import (
    PANDA_HOME,
    PANDA_LIMITS,
    TIME_LAWS,
    ExportConfig,
    PandaModel,
    TeachingSimulation,
    damped_least_squares_path,
    execute_joint_trajectory,
    execute_tool_trajectory,
    follow_path,
    robot_trajectory,
    self_motion,
)
from app.robot.timing import time_optimal_law
from app.splines import optimize_demonstration
from app.splines.orientation import rotation_matrices

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ("obstacle_course_synthetic", "tilted_welding_synthetic")


def _fmt(values, scale=1.0, digits=2) -> str:
    return ", ".join(f"{v * scale:.{digits}f}" for v in values)


def teaching(model: PandaModel) -> None:
    seconds = 5.0
    steps = int(seconds / model.timestep)
    data = mujoco.MjData(model.mj_model)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model.mj_model, data)
    bare = time.perf_counter() - start
    sim = TeachingSimulation(model)
    p0, _ = sim.tool_pose()
    start = time.perf_counter()
    for k in range(steps):
        sim.hand.position = p0 + 0.05 * np.array([np.sin(k * 1e-3), np.cos(k * 1e-3) - 1, 0.0])
        sim.step()
    loop = time.perf_counter() - start
    print(
        f"Teaching loop, {seconds:.0f} s at 1 kHz: {seconds / loop:.1f}x real time (goal >= 20x) "
        f"({loop / steps * 1e6:.1f} us/step); MuJoCo alone {seconds / bare:.0f}x"
    )


def poses(model: PandaModel, result) -> tuple[np.ndarray, np.ndarray]:
    columns = result.sample()
    positions = np.c_[columns["x"], columns["y"], columns["z"]]
    if "qw" in columns:
        rotations = rotation_matrices(np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]])
    else:
        rotations = np.broadcast_to(model.tool_pose(PANDA_HOME)[1], (len(positions), 3, 3))
    return positions, rotations


def best_of(repeats: int, function):
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - start)
    return min(times), value


def main() -> None:
    model = PandaModel()
    teaching(model)
    results = {
        name: optimize_demonstration(read_demonstration(ROOT / "recordings" / f"{name}.csv")) for name in SAMPLES
    }

    print("\nInverse kinematics (minimum-norm, app.robot.ik) vs plain damped least squares (baseline)")
    for name, result in results.items():
        positions, rotations = poses(model, result)
        seconds, path = best_of(3, lambda p=positions, r=rotations: follow_path(model, p, r))
        dls_seconds, baseline = best_of(
            1, lambda p=positions, r=rotations, q=path.q[0]: damped_least_squares_path(model, p, r, q)
        )
        travel = np.sum(np.abs(np.diff(path.q, axis=0)), axis=0)
        reference = np.sum(np.abs(np.diff(baseline, axis=0)), axis=0)
        duration = result.demonstration.duration
        goal = " (goal <= 0.3 s)" if name.startswith("obstacle") else ""
        print(
            f"  {name}: {len(positions)} poses of {duration:.0f} s: {seconds:.3f} s{goal}, "
            f"{seconds / len(positions) * 1e6:.0f} us/pose; baseline {dls_seconds:.2f} s; max pose error "
            f"{path.max_pose_error:.1e}"
        )
        print(
            f"    self-motion {self_motion(model, path.q):.2e} rad (goal < 0.5; baseline "
            f"{self_motion(model, baseline):.2e})"
        )
        print(f"    joint travel [rad] {_fmt(travel)}")
        print(f"    baseline     [rad] {_fmt(reference)}")
        print(f"    ratio to baseline  {_fmt(travel / np.maximum(reference, 1e-12), digits=3)} (goal <= 1.10)")

    print("\nTime-optimal law (TOPP-RA, joint velocity + acceleration) on the obstacle course's path")
    result = results["obstacle_course_synthetic"]
    positions, rotations = poses(model, result)
    q = follow_path(model, positions, rotations).q
    seconds, law = best_of(3, lambda: time_optimal_law(result.demonstration.u, q, positions, PANDA_LIMITS))
    print(f"  {len(q)} samples: {seconds:.3f} s (goal <= 1 s); duration {law.duration:.2f} s")
    seconds, _ = best_of(1, lambda: robot_trajectory(result, ExportConfig(time_law="time-optimal"), model))
    print(f"  whole export (IK + law + limit check at 1 kHz + sampling): {seconds:.3f} s")

    print(
        "\nLimit ratios per time law (peak |value| / limit, finite differences at 1 kHz; goal <= 1 but demonstration)"
    )
    keys = (
        "position",
        "velocity",
        "acceleration",
        "jerk",
        "cartesian_velocity",
        "cartesian_acceleration",
        "cartesian_jerk",
    )
    print("  " + " " * 40 + " ".join(f"{k.replace('cartesian_', 'cart_')[:9]:>9s}" for k in keys))
    for name, result in results.items():
        for law in TIME_LAWS:
            start = time.perf_counter()
            trajectory = robot_trajectory(result, ExportConfig(time_law=law), model)
            seconds = time.perf_counter() - start
            ratios = trajectory.ratios.values
            flag = "" if law == "demonstration" or trajectory.ratios.within_limits else "  EXCEEDED"
            label = f"{name[:18]} {law:14s} {trajectory.duration:6.2f} s"
            print(f"  {label:40s}" + " ".join(f"{ratios[k]:9.3f}" for k in keys) + f"  ({seconds:.2f} s){flag}")

    print("\nExecution of each exported time law (joint impedance, 1 kHz): worst joint's PAV error and torque")
    for name, result in results.items():
        for law in TIME_LAWS:
            trajectory = robot_trajectory(result, ExportConfig(time_law=law), model)
            log = execute_joint_trajectory(model, trajectory.columns["t"], trajectory.joint_positions)
            figures = log.pav()
            print(
                f"  {name[:18]} {law:14s} {trajectory.duration:6.2f} s: error "
                f"{max(figures['pav_tracking_error']) * 1e3:6.2f} mrad, torque {max(figures['pav_torque']):5.1f} N m"
            )

    print("\nTable I (joint impedance, Franka gains, armature 0.1 kg m^2, 1 kHz): raw vs optimized")
    for name, result in results.items():
        demo = result.demonstration
        raw, _ = execute_tool_trajectory(model, demo.t, demo.position, demo.quaternion)
        columns = result.sample()
        quaternions = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
        optimized, _ = execute_tool_trajectory(
            model, demo.t, np.c_[columns["x"], columns["y"], columns["z"]], quaternions
        )
        before, after = raw.pav(), optimized.pav()
        print(f"  {name}")
        print(f"    PAV tracking error [mrad] raw       {_fmt(before['pav_tracking_error'], 1e3, 3)}")
        print(f"    PAV tracking error [mrad] optimized {_fmt(after['pav_tracking_error'], 1e3, 3)}")
        print(f"    PAV torque [N m]          raw       {_fmt(before['pav_torque'])}")
        print(f"    PAV torque [N m]          optimized {_fmt(after['pav_torque'])}")


if __name__ == "__main__":
    main()
