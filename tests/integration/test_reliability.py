"""Reliability and security of the studio: crashes mid-save, concurrent users, secure defaults, budgets."""

from __future__ import annotations

import concurrent.futures
import json
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support import ROOT, StudioProcess, multipart, wait_for

from app.api import create_app
from app.errors import BudgetExceededError, DemonstrationError, InfeasibleError
from app.splines import Demonstration, OptimizationConfig, optimize_demonstration
from app.studio import Studio

SAMPLE = ROOT / "recordings" / "obstacle_course_synthetic.csv"


def _start(folder: Path, script: Path | None = None, env: dict | None = None) -> StudioProcess:
    return StudioProcess(folder, script=script, env=env)


def _post_recording(base: str, name: str, data: bytes, timeout: float = 30) -> dict:
    body, content_type = multipart({"file": ("demo.csv", data), "name": ("", name.encode())})
    request = urllib.request.Request(f"{base}/api/recordings", body, {"Content-Type": content_type})
    with urllib.request.urlopen(request, timeout=timeout) as response:
        return json.loads(response.read())


def _list(base: str) -> list[dict]:
    with urllib.request.urlopen(f"{base}/api/recordings", timeout=10) as response:
        return json.loads(response.read())


def test_sigkill_in_the_middle_of_a_save_loses_nothing(tmp_path):
    """Kill -9 during a save: earlier recordings are intact, no half file is listed, restart lists them all."""
    folder = tmp_path / "recordings"
    data = SAMPLE.read_bytes()
    hold = tmp_path / "hold-writes"  # while it exists, the server's writes stop half-way
    env = {"STUDIO_TEST_HOLD_WRITES": str(hold)}
    server = _start(folder, script=ROOT / "tests" / "integration" / "slow_save_server.py", env=env)
    try:
        kept = [_post_recording(server.base, f"kept-{k}", data) for k in range(2)]
        snapshot = {p.name: p.read_bytes() for p in folder.iterdir()}
        hold.touch()
        pool = concurrent.futures.ThreadPoolExecutor(1)
        pool.submit(_post_recording, server.base, "interrupted", data)
        assert wait_for(lambda: list(folder.glob(".*.part")), timeout=20), "the save never started"
        server.process.send_signal(signal.SIGKILL)
        server.process.wait(timeout=10)
        pool.shutdown(wait=False, cancel_futures=True)
    finally:
        server.stop()
    for name, content in snapshot.items():
        assert (folder / name).read_bytes() == content, f"{name} changed"
    server = _start(folder)
    try:
        listed = _list(server.base)
    finally:
        server.stop()
    assert sorted(e["id"] for e in listed if not e["sample"]) == sorted(e["id"] for e in kept)
    assert not list(folder.glob(".*.part")), "the restart cleans the leftovers of the interrupted save"
    for entry in listed:
        if not entry["sample"]:
            assert entry["n_samples"] == 6001


ROUNDS = 3  # optimizations (each followed by its download) a client asks for


def test_concurrent_clients_optimize_and_download_without_errors(tmp_path):
    """8 concurrent clients, each optimizing and downloading its result 3 times: no error, files intact."""
    folder = tmp_path / "recordings"
    server = _start(folder)
    base = server.base
    try:
        entry = _post_recording(base, "shared", SAMPLE.read_bytes())
        before = (folder / f"{entry['id']}.csv").read_bytes()
        rng = np.random.default_rng(0)
        busy: list[int] = []

        def client(seed: int) -> list[int]:
            local = np.random.default_rng(seed)
            statuses = []
            rounds = 0
            while rounds < ROUNDS:
                payload = json.dumps(
                    {
                        "rho_min": float(local.uniform(0.004, 0.008)),
                        "constraint": ["box", "ball", "cylinder"][local.integers(3)],
                    }
                ).encode()
                request = urllib.request.Request(
                    f"{base}/api/recordings/{entry['id']}/optimize", payload, {"Content-Type": "application/json"}
                )
                try:
                    with urllib.request.urlopen(request, timeout=60) as response:
                        statuses.append(response.status)
                        result_id = json.loads(response.read())["result_id"]
                except urllib.error.HTTPError as error:  # a full pool answers 503 at once, with Retry-After
                    assert error.code == 503 and error.headers["Retry-After"], error.read()
                    busy.append(1)
                    time.sleep(0.05)
                    continue
                rounds += 1
                url = f"{base}/api/recordings/{entry['id']}/trajectory.csv?rate=20&result={result_id}"
                # An export waits in the optimizations' pool: a full pool answers 503 with Retry-After, and the
                # result stays, so the client asks again after the time the studio names, as a client should
                # (a fixed number of quick retries ran out once while a browser test loaded the machine).
                deadline = time.monotonic() + 180
                while True:
                    try:
                        with urllib.request.urlopen(url, timeout=60) as r:
                            assert r.headers["X-Result-Id"] == result_id  # each caller gets its own result
                            text = r.read().decode()
                            statuses.append(r.status)
                            assert text.startswith("t,x,y,z") and text.count("\n") == 1202  # header + 60 s at 20 Hz
                        break
                    except urllib.error.HTTPError as error:
                        assert error.code == 503 and error.headers["Retry-After"], error.read()
                        assert time.monotonic() < deadline, "the export was answered 503 for 3 minutes"
                        busy.append(1)
                        time.sleep(float(error.headers["Retry-After"]))
            return statuses

        with concurrent.futures.ThreadPoolExecutor(8) as pool:
            results = list(pool.map(client, rng.integers(0, 1000, 8)))
        statuses = [s for r in results for s in r]
        assert len(statuses) == 8 * ROUNDS * 2 and all(s == 200 for s in statuses)  # every optimize and download
        assert (folder / f"{entry['id']}.csv").read_bytes() == before
    finally:
        server.stop()


def test_binding_elsewhere_warns_and_defaults_are_loopback():
    """The servers bind to 127.0.0.1 by default; another address prints a warning."""
    from app.cli.serve import parse_args

    assert parse_args([]).host == "127.0.0.1"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "server.py"), "--host", "0.0.0.0", "--port", "8123", "--viser-port", "8123"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "warning: binding to 0.0.0.0" in proc.stderr
    assert proc.returncode != 0 and "--port and --viser-port must differ" in proc.stderr
    proc = subprocess.run(
        [sys.executable, str(ROOT / "server.py"), "--port", "0"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2
    assert proc.stderr == "error: python server.py: argument --port: port must be in [1, 65535], got 0 (see --help)\n"


def test_no_route_reads_outside_static_and_recordings(tmp_path):
    """Path traversal through /static and the recording ids is refused; CORS stays closed."""
    client = TestClient(create_app(Studio.open(tmp_path)))
    for path in (
        "/static/../app/server.py",
        "/static/%2e%2e/app/server.py",
        "/static/..%2fpyproject.toml",
        "/api/recordings/..%2f..%2fpyproject.toml",
        "/api/recordings/%2e%2e/trajectory.csv",
    ):
        response = client.get(path)
        assert response.status_code in (404, 400), path
        assert "dependencies" not in response.text and "import" not in response.text
    response = client.get("/api/health", headers={"Origin": "http://evil.example"})
    assert "access-control-allow-origin" not in {k.lower() for k in response.headers}
    preflight = client.options(
        "/api/recordings", headers={"Origin": "http://evil.example", "Access-Control-Request-Method": "POST"}
    )
    assert "access-control-allow-origin" not in {k.lower() for k in preflight.headers}


def _noisy_demo(n: int = 6000) -> Demonstration:
    rng = np.random.default_rng(0)
    t = np.linspace(0, 60, n)
    position = np.c_[0.4 + 0.1 * np.sin(t / 5), 0.1 * np.cos(t / 7), 0.3 + 0 * t] + 1e-3 * rng.normal(size=(n, 3))
    return Demonstration(t, position, stiffness=np.ones(n))


def test_time_budget_stops_a_long_optimization_with_an_explanation():
    """rho far below the noise makes the search scan many N: a short budget ends it with BudgetExceededError."""
    with pytest.raises(BudgetExceededError, match="time budget"):
        optimize_demonstration(_noisy_demo(), OptimizationConfig(rho_min=1e-5, rho_max=2e-5, time_budget_s=0.3))


def test_an_infeasible_tolerance_is_reported_as_infeasible():
    """A 1 cm zig-zag within 20 ms (inside one knot span at every N) cannot meet 10 um: InfeasibleError."""
    t = np.sort(np.r_[np.linspace(0, 10, 30), 5.0 + np.linspace(0.001, 0.02, 20)])
    zigzag = 0.01 * ((np.arange(t.size) % 2) * 2 - 1) * ((t > 5) & (t < 5.03))
    demo = Demonstration(t, np.c_[0.01 * t, zigzag, 0 * t], stiffness=np.ones(t.size))
    config = OptimizationConfig(rho_min=1e-5, rho_max=1e-5, constraint="ball", time_budget_s=60)
    with pytest.raises(InfeasibleError, match="no spline with up to 50 control points"):
        optimize_demonstration(demo, config)


def test_a_demonstration_that_stands_still_is_explained_or_solved():
    """Standing still: the paper's raw-difference cylinder axis is explained as undefined; the smooth
    axis (default) and ball constraints give the point itself."""
    t = np.linspace(0, 5, 500)
    demo = Demonstration(t, np.tile([0.4, 0.0, 0.3], (500, 1)), stiffness=np.zeros(500))
    with pytest.raises(DemonstrationError, match="never moves"):
        optimize_demonstration(demo, OptimizationConfig(tangent="paper"))
    assert optimize_demonstration(demo).position.max_violation_ratio <= 1e-9
    result = optimize_demonstration(demo, OptimizationConfig(constraint="ball"))
    assert result.position.max_violation_ratio <= 1e-9


def test_a_path_that_doubles_back_is_optimized_within_tolerance():
    """Out and back along the same line (tangents flip): every sample stays in its cylinder."""
    t = np.linspace(0, 10, 1000)
    x = 0.4 + 0.2 * np.sin(np.pi * t / 10) ** 2 * np.sign(np.cos(np.pi * t / 10))
    rng = np.random.default_rng(1)
    position = np.c_[x, 0 * t, 0.3 + 0 * t] + 5e-4 * rng.normal(size=(1000, 3))
    result = optimize_demonstration(Demonstration(t, position, stiffness=np.full(1000, 0.5)))
    assert result.position.max_violation_ratio <= 1 + 1e-6


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rho_min": 0.5, "rho_max": 1.0}, None),
        ({"lam": 1e3}, None),
        ({"rho_min": 1e300, "rho_max": 1e301}, r"rho_min must be in \[1e-05, 1\] m"),
        ({"lam": 1e308}, r"lambda must be in \[0, 1000\]"),
        ({"lam": float("inf")}, "lambda must be a finite number"),
        ({"rho_max": float("nan")}, "rho_max must be a finite number"),
    ],
)
def test_absurd_rho_and_lambda(kwargs, message):
    """Extreme values within the declared ranges give a valid answer; others are refused with the range."""
    demo_text = SAMPLE.read_text()
    from app.io import parse_demonstration_csv

    demo = parse_demonstration_csv(demo_text)
    if message is not None:
        with pytest.raises(ValueError, match=message):
            OptimizationConfig(**kwargs)
        return
    result = optimize_demonstration(demo, OptimizationConfig(**kwargs))
    assert np.isfinite(result.position.spline.control_points).all()
    assert result.position.max_violation_ratio <= 1 + 1e-6


def test_server_keeps_serving_after_bad_requests(tmp_path):
    """A burst of bad requests, then a good one: the server still answers correctly."""
    server = _start(tmp_path / "recordings")
    try:
        for data in (b"", b"\x00\x01", b"t,x\n1,2\n", b"a;b;c\n" * 1000):
            with pytest.raises(urllib.error.HTTPError) as error:
                _post_recording(server.base, "bad", data)
            assert error.value.code == 422
        assert _post_recording(server.base, "good", SAMPLE.read_bytes())["n_samples"] == 6001
    finally:
        server.stop()
