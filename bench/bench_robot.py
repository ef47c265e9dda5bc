"""Benchmark of the simulated Panda (issue 4): teaching loop real-time factor, trajectory IK, execution.

    python bench/bench_robot.py

Goals: the teaching loop (1 kHz physics plus the eq. 17 controller) >= 20x real time headless;
inverse kinematics of a 60 s trajectory at 100 Hz <= 1 s. The baseline in the same process is
MuJoCo stepping the arm with no controller. Figures are printed, never asserted.
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from app.robot import PandaModel, TeachingSimulation, execute_tool_trajectory, trajectory_ik
from app.io import read_demonstration

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    model = PandaModel()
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
    teaching = time.perf_counter() - start
    print(
        f"Teaching loop, {seconds:.0f} s at 1 kHz: {seconds / teaching:.1f}x real time "
        f"({teaching / steps * 1e6:.1f} us/step); MuJoCo alone {seconds / bare:.0f}x "
        f"({bare / steps * 1e6:.1f} us/step); controller overhead {teaching / bare:.1f}x"
    )

    demo = read_demonstration(ROOT / "recordings" / "obstacle_course_synthetic.csv")
    start = time.perf_counter()
    q = trajectory_ik(model, demo.position)
    ik = time.perf_counter() - start
    print(
        f"IK of a {demo.duration:.0f} s trajectory at 100 Hz ({len(q)} poses): {ik:.2f} s "
        f"({ik / len(q) * 1e6:.0f} us/pose)"
    )

    start = time.perf_counter()
    log, _ = execute_tool_trajectory(model, demo.t, demo.position)
    execution = time.perf_counter() - start
    print(
        f"Execution (IK + {demo.duration:.0f} s of 1 kHz tracking): {execution:.2f} s, "
        f"{demo.duration / execution:.1f}x real time"
    )


if __name__ == "__main__":
    main()
