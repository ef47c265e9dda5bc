"""Benchmark of the 3D studio as a user sees it: slider to spline, the page's slider, a fast drag, the take.

    python bench/bench_studio.py [--sizes 6000 57000] [--moves 12]

Runs the real StudioGui loop on a viser server bound to 127.0.0.1 and the FastAPI app (uvicorn in a
thread, also on 127.0.0.1), with a websocket client that speaks viser's protocol and decodes every
message as the browser does. For each size of demonstration:
1. the 3D panel: the client moves the rho_min slider (a ``GuiUpdateMessage``, as a browser sends
   while dragging) and times until the redrawn scene node ``/splines/constrained`` reaches it;
2. the page: ``PUT /api/selection`` with a new rho_min, timed until the page's event stream
   (``GET /api/events``) announces the optimization (``optimized``) and the selection of its result;
3. a drag: 20 slider values at 50 Hz; the time from the last move until the last value's spline
   reaches the client, and how many optimizations ran (newest wins: no backlog).
Beside each figure it prints the core's own time (search + solve of that very run, from the result),
so the overhead of the loop is visible. Then a take after the studio ran a while (exactly 100 Hz).
Figures are printed, never asserted. Today's figures (main 9e048df, before the live loop): optimize ->
spline median 137 ms, max 381 ms, the sliders applied only on Enter.
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import statistics
import sys
import tempfile
import threading
import time
import urllib.request
from functools import partial
from pathlib import Path

import msgspec
import numpy as np
import viser
import zstandard
from websockets.sync.client import connect

from app.api import create_app
from app.demonstration import Demonstration
from app.gui import StudioGui
from app.io import demonstration_csv
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = "obstacle_course_synthetic"
FILES = (f"{SAMPLE}.csv", f"{SAMPLE}_semg.csv", "mvc_calibration_synthetic_semg.csv")
TODAY = {"median_ms": 137, "max_ms": 381}


def _port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _client_process(port: int, commands, arrivals) -> None:
    """A browser tab's part, in a process of its own (as a browser decodes in its own process): connect, send
    what the parent asks, decode every message and report (arrival time, type, name, label, uuid)."""
    ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
    zstd = zstandard.ZstdDecompressor()
    camera = {
        "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (1.0, -1.0, 1.0), "fov": 1.0,
        "near": 0.01, "far": 100.0, "image_height": 800, "image_width": 1000, "look_at": (0.4, 0.0, 0.2),
        "up_direction": (0.0, 0.0, 1.0),
    }  # fmt: skip
    ws.send(msgspec.msgpack.encode(camera))

    def forward() -> None:
        while (message := commands.get()) is not None:
            ws.send(msgspec.msgpack.encode(message))
        ws.close()

    threading.Thread(target=forward, daemon=True).start()
    try:
        while True:
            raw = ws.recv()
            now = time.perf_counter()  # CLOCK_MONOTONIC: the parent's clock too
            size, compressed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
            inner = msgspec.msgpack.decode(zstd.decompress(raw[16 : 16 + compressed], max_output_size=size))
            arrivals.put(
                [
                    (now, m["type"], m.get("name", ""), (m.get("props") or {}).get("label"), m.get("uuid"))
                    for m in inner["messages"]
                ]
            )
    except Exception:  # the connection closed
        arrivals.put(None)


class SceneClient:
    """A websocket client of the scene in a child process, decoding what the server sends as the browser does."""

    def __init__(self, port: int) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self._commands, self._arrivals = context.Queue(), context.Queue()
        self._process = context.Process(
            target=_client_process, args=(port, self._commands, self._arrivals), daemon=True
        )
        self._process.start()
        self.seen: list[tuple] = []

    def send(self, message: dict) -> None:
        self._commands.put(message)

    def messages(self, seconds: float):
        """Yield (arrival time, type, name) of what arrives within ``seconds``."""
        deadline = time.perf_counter() + seconds
        while (left := deadline - time.perf_counter()) > 0:
            try:
                batch = self._arrivals.get(timeout=left)
            except Exception:
                return
            if batch is None:
                return
            self.seen += batch
            for now, kind, name, _, _ in batch:
                yield now, kind, name

    def uuid_of(self, label: str, kind: str, timeout: float = 60.0) -> str:
        deadline = time.perf_counter() + timeout
        while True:
            for _, seen_kind, _, seen_label, uuid in self.seen:
                if seen_kind == kind and seen_label == label:
                    return uuid
            if time.perf_counter() > deadline:
                raise LookupError(f"no {kind} labelled {label!r}")
            for _ in self.messages(0.1):
                pass

    def until_redrawn(self, gui, value_mm: float, before: np.ndarray, timeout: float = 30.0) -> float | None:
        """When the client has the spline of rho_min = value_mm: the new /splines/constrained node, or the
        new tube when that value's spline is the one already drawn (the constraints did not move it)."""
        deadline = time.perf_counter() + timeout
        tube = None
        while time.perf_counter() < deadline:
            for now, kind, name in self.messages(0.005):
                if kind == "LineSegmentsMessage" and name == "/splines/constrained":
                    return now
                if name.startswith("/tube/") and tube is None:
                    tube = now
            result = gui.result
            if (
                tube is not None
                and result is not None
                and abs(result.config.rho_min - value_mm * 1e-3) < 1e-12
                and np.array_equal(result.position.spline.control_points, before)
            ):
                return tube
        return None

    def close(self) -> None:
        self._commands.put(None)
        self._process.join(timeout=5)


class EventStream:
    """The page's event stream (GET /api/events): records (arrival time, event, data) in a thread."""

    def __init__(self, base: str) -> None:
        self.events: list[tuple[float, str, dict]] = []
        self._response = urllib.request.urlopen(f"{base}/api/events", timeout=600)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        event = None
        for raw in self._response:
            line = raw.decode().rstrip("\n")
            if line.startswith("event:"):
                event = line[6:].strip()
            elif line.startswith("data:") and event:
                self.events.append((time.perf_counter(), event, json.loads(line[5:])))

    def wait(self, check, since: int, timeout: float = 30.0) -> float | None:
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            for arrived, event, data in self.events[since:]:
                if check(event, data):
                    return arrived
            time.sleep(0.001)
        return None


def _stats(values: list[float]) -> str:
    ms = sorted(1e3 * v for v in values)
    p95 = ms[min(len(ms) - 1, int(round(0.95 * (len(ms) - 1))))]
    return f"median {statistics.median(ms):.0f} ms, p95 {p95:.0f} ms, max {ms[-1]:.0f} ms"


CORE: dict[int, float] = {}  # id(result) -> seconds of TrajectoryOptimizer.optimize that made it


def _time_the_core(optimizer) -> None:
    """Record the wall time of every bare optimization (the core's own time, printed beside each figure)."""
    bare = optimizer.optimize

    def timed(demo, config=None):
        start = time.perf_counter()
        result = bare(demo, config)
        CORE[id(result)] = time.perf_counter() - start
        return result

    optimizer.optimize = timed


def _core_ms(gui) -> float:
    return 1e3 * CORE.get(id(gui.result), float("nan"))


def _long_take(folder: Path, n: int, samples: Path) -> str:
    """The sample resampled to n samples (its own stiffness column, no sEMG): a long take."""
    from app.io import parse_demonstration_csv

    demo = parse_demonstration_csv((samples / f"{SAMPLE}.csv").read_text())
    t = np.linspace(demo.t[0], demo.t[-1], n)
    position = np.stack([np.interp(t, demo.t, demo.position[:, k]) for k in range(3)], axis=1)
    long = Demonstration(t=t, position=position, stiffness=np.interp(t, demo.t, demo.stiffness))
    name = f"long_take_{n}"
    (folder / f"{name}.csv").write_text(demonstration_csv(long))
    return name


def _select(gui, client, recording: str) -> None:
    gui.studio.selection.update("page", recording_id=recording)
    deadline = time.perf_counter() + 120
    while (gui.results.demo_id != recording or gui.result is None) and time.perf_counter() < deadline:
        for _ in client.messages(0.05):
            pass
    for _ in client.messages(1.0):  # the backlog of the first drawing
        pass


def _walk(rng, moves: int) -> list[float]:
    """Slider values as a drag gives them: steps of 0.1-0.5 mm from 5 mm, within 3-7 mm."""
    values, value = [], 5.0
    for _ in range(moves):
        step = rng.uniform(0.1, 0.5) * rng.choice([-1.0, 1.0])
        value = float(np.clip(round(value + step, 2), 3.0, 7.0))
        values.append(value if not values or value != values[-1] else round(value + 0.1, 2))
    return values


def _panel(gui, client, values) -> tuple[list[float], list[float]]:
    slider = client.uuid_of("rho_min [mm]", "GuiSliderMessage")
    latencies, cores = [], []
    for value in values:
        before = gui.result.position.spline.control_points
        start = time.perf_counter()
        client.send({"type": "GuiUpdateMessage", "uuid": slider, "updates": {"value": value}})
        arrived = client.until_redrawn(gui, value, before)
        if arrived is None:
            print(f"  no spline arrived after rho_min = {value} mm")
            continue
        latencies.append(arrived - start)
        cores.append(_core_ms(gui))
    return latencies, cores


def _shows(rho_min: float, event: str, data: dict) -> bool:
    """The selection event of the scene's result for this rho_min."""
    return (
        event == "selection"
        and data.get("source") == "gui"
        and bool(data.get("result_id"))
        and abs(data["parameters"].get("rho_min", 0) - rho_min) < 1e-12
    )


def _page(gui, base: str, events: EventStream, values) -> tuple[list[float], list[float], list[float]]:
    optimized, selected, cores = [], [], []
    for value in values:
        since = len(events.events)
        body = json.dumps({"parameters": {"rho_min": value * 1e-3}}).encode()
        request = urllib.request.Request(
            f"{base}/api/selection", body, {"Content-Type": "application/json"}, method="PUT"
        )
        start = time.perf_counter()
        urllib.request.urlopen(request, timeout=30).read()
        done = events.wait(lambda e, d: e == "optimized", since)
        shown = events.wait(partial(_shows, value * 1e-3), since)
        if done is None or shown is None:
            print(f"  the page heard nothing after rho_min = {value} mm")
            continue
        optimized.append(done - start)
        selected.append(shown - start)
        cores.append(_core_ms(gui))
    return optimized, selected, cores


def _drag(gui, client, low: float, high: float) -> None:
    slider = client.uuid_of("rho_min [mm]", "GuiSliderMessage")
    values = np.round(np.linspace(low, high, 20), 2)
    submitted = gui.results.live.submitted
    last_sent = 0.0
    for value in values:
        client.send({"type": "GuiUpdateMessage", "uuid": slider, "updates": {"value": float(value)}})
        last_sent = time.perf_counter()
        for _ in client.messages(0.02):
            pass
    deadline = time.perf_counter() + 30
    while time.perf_counter() < deadline and not (
        gui.result is not None and abs(gui.result.config.rho_min - values[-1] * 1e-3) < 1e-12
    ):
        for _ in client.messages(0.005):
            pass
    finished = time.perf_counter()
    ran = gui.results.live.submitted - submitted
    print(
        f"  drag of 20 values at 50 Hz: the last value's spline {1e3 * (finished - last_sent):.0f} ms after the "
        f"last move (goal <= 200 ms); {ran} optimizations ran for 20 values (newest wins), "
        f"{'none' if gui.results.live.in_flight is None else 'one'} still in flight"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[6000, 57000])
    parser.add_argument("--moves", type=int, default=12, help="slider moves timed per face and size")
    parser.add_argument(
        "--samples",
        type=Path,
        default=ROOT / "recordings",
        help="the folder of the sample files (e.g. an older version of the sample, to compare)",
    )
    args = parser.parse_args()
    import uvicorn

    folder = Path(tempfile.mkdtemp(prefix="studio-bench-"))
    for name in FILES:
        shutil.copy(args.samples / name, folder / name)
    studio = Studio.open(folder)
    studio.set_calibration_from_semg((folder / FILES[2]).read_text(), persist=False)
    _time_the_core(studio.optimizer)
    scene_port, api_port = _port(), _port()
    server = viser.ViserServer(host="127.0.0.1", port=scene_port, verbose=False)
    gui = StudioGui(server, studio, initial=SAMPLE)
    app = create_app(studio, scene_state=gui.snapshot)
    api = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=api_port, log_level="warning"))
    threading.Thread(target=api.run, daemon=True).start()
    base = f"http://127.0.0.1:{api_port}"
    while not api.started:
        time.sleep(0.05)
    client = SceneClient(scene_port)
    events = EventStream(base)
    recordings = {}
    for n in args.sizes:
        recordings[n] = SAMPLE if n == 6000 else _long_take(folder, n, args.samples)
    print(f"Slider to spline (today, main 9e048df: median {TODAY['median_ms']} ms, max {TODAY['max_ms']} ms; "
          "goals: median <= 30 / p95 <= 60 ms at 6,000 samples, <= 60 / <= 120 ms at 57,000)")  # fmt: skip
    rng = np.random.default_rng(0)
    for recording in recordings.values():
        _select(gui, client, recording)
        print(f"{gui.demo.n_samples} samples ({recording}):")
        values = _walk(rng, args.moves)
        latencies, cores = _panel(gui, client, values)
        if latencies:
            print(f"  3D panel slider -> /splines/constrained on the client: {_stats(latencies)}; "
                  f"core {statistics.median(cores):.1f} ms median")  # fmt: skip
        values = _walk(rng, args.moves)
        optimized, selected, cores = _page(gui, base, events, values)
        if optimized:
            print(f"  page PUT /api/selection -> 'optimized' event: {_stats(optimized)}; -> the result's selection "
                  f"event: {_stats(selected)}; core {statistics.median(cores):.1f} ms median")  # fmt: skip
        _drag(gui, client, 3.0, 7.0)
        print(f"  parses so far: {dict(studio.store.parsed.parses)} (one per file version)")

    # A take after the studio has run for a while.
    _select(gui, client, SAMPLE)
    uptime = gui.sim.time
    gui.intents.set(recording=True)
    while not gui.recorder.active:
        time.sleep(0.01)
    time.sleep(3.0)
    gui.intents.set(recording=False)
    while gui.recorder.active:
        time.sleep(0.01)
    rec = gui.recorder
    span = rec.sim_stop - rec.sim_start
    steps = np.diff(rec.t)
    print(
        f"Take after {uptime:.0f} s of simulated uptime: {rec.count} samples in {span:.2f} s of simulated time "
        f"= {(rec.count - 1) / span:.1f} steps per s; stamps {steps.min() * 1e3:.6f}-{steps.max() * 1e3:.6f} ms apart"
    )
    client.close()
    gui.stop()
    server.stop()
    api.should_exit = True
    sys.exit(0)


if __name__ == "__main__":
    main()
