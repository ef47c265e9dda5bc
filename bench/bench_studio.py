"""Benchmark of the 3D studio (issue 6): scene update rate while dragging, slider-to-spline latency.

    python bench/bench_studio.py

Runs the real StudioGui loop on a viser server bound to 127.0.0.1, drags the virtual hand for 5 s
as the gizmo callback would, and measures the loop's update rate (goal >= 30 per second); then moves
rho_min as the slider callback would and measures the time until the new spline is drawn (goal
<= 200 ms for the sample). A baseline in the same process is the bare optimization of the same
change. Figures are printed, never asserted.
"""

from __future__ import annotations

import shutil
import socket
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import viser

from app.gui import StudioGui
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="studio-bench-"))
    shutil.copy(ROOT / "recordings" / "obstacle_course_synthetic.csv", folder)
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    studio = Studio.open(folder)
    gui = StudioGui(server, studio, initial="obstacle_course_synthetic")
    while gui.version < 1:
        time.sleep(0.05)
    start_pose, _ = gui.sim.tool_pose()
    ticks, t0 = [], time.perf_counter()
    while time.perf_counter() - t0 < 5.0:
        phase = time.perf_counter() - t0
        with gui.intents.lock:
            gui.intents.target_position = start_pose + 0.05 * np.array([np.sin(phase), np.cos(phase) - 1, 0.0])
            gui.intents.target_wxyz = np.array([0.0, 1.0, 0.0, 0.0])
        ticks.append(gui.tick_seconds)
        time.sleep(0.02)
    steps = int(round(5.0 / gui.model.timestep))
    print(
        f"Dragging: loop tick {statistics.median(ticks) * 1e3:.1f} ms median, {max(ticks) * 1e3:.1f} ms max "
        f"of a 20 ms period -> {1.0 / max(0.02, statistics.median(ticks)):.0f} scene updates/s; "
        f"physics {gui.sim.time:.1f} s simulated ({steps} steps expected)"
    )
    latencies, bare = [], []
    for value in (4.0, 6.0, 4.5, 5.5, 5.0):
        before = gui.version
        start = time.perf_counter()
        gui.rho_min.value = value
        gui._request_optimization()
        while gui.version == before:
            time.sleep(0.002)
        latencies.append(time.perf_counter() - start)
        t1 = time.perf_counter()
        studio.optimizer.optimize(gui.demo, gui._config())
        bare.append(time.perf_counter() - t1)
    print(
        f"Slider to new spline: median {statistics.median(latencies) * 1e3:.0f} ms, max {max(latencies) * 1e3:.0f} ms "
        f"(debounce {80} ms included); bare re-optimization {statistics.median(bare) * 1e3:.0f} ms "
        f"(ratio {statistics.median(latencies) / statistics.median(bare):.1f}x)"
    )
    gui.stop()
    server.stop()


if __name__ == "__main__":
    main()
