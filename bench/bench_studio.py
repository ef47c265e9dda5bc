"""Benchmark of the 3D studio: scene updates a browser tab really receives, slider-to-spline latency, take rate.

    python bench/bench_studio.py

Runs the real StudioGui loop on a viser server bound to 127.0.0.1 with a websocket client that
speaks viser's protocol, as a browser tab does. While the virtual hand is dragged for 5 s it
counts the pose updates of the Panda's last link that reach the client (goal >= 30 per second).
Then it applies new rho_min values as the Optimize panel does and times each one until the new
constrained spline reaches the client (goal <= 200 ms for the sample); the baseline in the same
process is the bare re-optimization of the same change. Last, it records a 3 s take after the
studio has run for a while and prints its rate in simulated time (exactly 100 Hz expected).
Figures are printed, never asserted.
"""

from __future__ import annotations

import shutil
import socket
import statistics
import tempfile
import time
from pathlib import Path

import msgspec
import numpy as np
import viser
import zstandard
from websockets.sync.client import connect

from app.gui import StudioGui
from app.gui.parameters import panel_config, panel_values
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = "obstacle_course_synthetic"


class SceneClient:
    """A websocket client of the scene: decodes what the server sends, as the browser does."""

    def __init__(self, port: int) -> None:
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self._zstd = zstandard.ZstdDecompressor()
        camera = {
            "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (1.0, -1.0, 1.0), "fov": 1.0,
            "near": 0.01, "far": 100.0, "image_height": 800, "image_width": 1000, "look_at": (0.4, 0.0, 0.2),
            "up_direction": (0.0, 0.0, 1.0),
        }  # fmt: skip
        self.ws.send(msgspec.msgpack.encode(camera))

    def messages(self, seconds: float):
        """Yield (arrival time, message) for ``seconds``."""
        deadline = time.perf_counter() + seconds
        while (left := deadline - time.perf_counter()) > 0:
            try:
                raw = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            now = time.perf_counter()
            size, compressed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
            inner = msgspec.msgpack.decode(self._zstd.decompress(raw[16 : 16 + compressed], max_output_size=size))
            for message in inner["messages"]:
                yield now, message


def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="studio-bench-"))
    shutil.copy(ROOT / "recordings" / f"{SAMPLE}.csv", folder / f"{SAMPLE}.csv")
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    studio = Studio.open(folder)
    gui = StudioGui(server, studio, initial=SAMPLE)
    while gui.version < 1:
        time.sleep(0.05)
    client = SceneClient(port)
    for _ in client.messages(2.0):  # the backlog: meshes, panels, the first result
        pass

    # Dragging: count the link-7 poses the client receives.
    start_pose, _ = gui.sim.tool_pose()
    arrivals, ticks, updates_before = [], [], gui.updates
    t0 = time.perf_counter()
    while (phase := time.perf_counter() - t0) < 5.0:
        target = start_pose + 0.05 * np.array([np.sin(phase), np.cos(phase) - 1.0, 0.0])
        gui.intents.set(target_position=target, target_wxyz=np.array([0.0, 1.0, 0.0, 0.0]))
        for now, message in client.messages(0.02):
            if message["type"] == "SetPositionMessage" and message["name"] == "/robot/panda_link7":
                arrivals.append(now)
        ticks.append(gui.tick_seconds)
    span = arrivals[-1] - arrivals[0] if len(arrivals) > 1 else float("nan")
    gaps = np.diff(arrivals) if len(arrivals) > 1 else np.array([np.nan])
    print(
        f"Dragging 5 s: {len(arrivals)} link poses received = {(len(arrivals) - 1) / span:.1f} scene updates/s "
        f"(goal >= 30), largest gap {gaps.max() * 1e3:.0f} ms; loop ticks {gui.updates - updates_before} "
        f"({statistics.median(ticks) * 1e3:.1f} ms median tick of a 20 ms period, {max(ticks) * 1e3:.1f} ms max)"
    )

    # Slider to spline: time until the new constrained spline reaches the client.
    latencies, bare = [], []
    for value in (4.0, 6.0, 4.5, 5.5, 5.0):
        config = panel_config(panel_values() | {"rho_min": value}, gui.wanted)
        start = time.perf_counter()
        gui.intents.request("optimize", config)
        arrived = None
        while arrived is None and time.perf_counter() - start < 30:
            for now, message in client.messages(0.05):
                if message["type"] == "LineSegmentsMessage" and message["name"] == "/splines/constrained":
                    arrived = now
        latencies.append(arrived - start)
        t1 = time.perf_counter()
        studio.optimizer.optimize(gui.demo, config)
        bare.append(time.perf_counter() - t1)
    print(
        f"Optimize to spline on screen: median {statistics.median(latencies) * 1e3:.0f} ms, "
        f"max {max(latencies) * 1e3:.0f} ms (goal <= 200 ms); "
        f"bare re-optimization {statistics.median(bare) * 1e3:.0f} ms "
        f"(ratio {statistics.median(latencies) / statistics.median(bare):.1f}x)"
    )

    # A take after the studio has run for a while.
    uptime = gui.sim.time
    gui.intents.set(recording=True)
    while not gui.recorder.active:
        time.sleep(0.01)
    sim_start = gui.sim.time
    time.sleep(3.0)
    gui.intents.set(recording=False)
    while gui.recorder.active:
        time.sleep(0.01)
    sim_span = gui.sim.time - sim_start
    steps = np.diff(gui.recorder.t)
    print(
        f"Take after {uptime:.0f} s of simulated uptime: {gui.recorder.count} samples in {sim_span:.2f} s of simulated "
        f"time = {(gui.recorder.count - 1) / sim_span:.1f} steps per s; "
        f"stamps {steps.min() * 1e3:.6f}-{steps.max() * 1e3:.6f} ms apart"
    )
    client.ws.close()
    gui.stop()
    server.stop()


if __name__ == "__main__":
    main()
