"""Reliability and security of the studio: crashes mid-save, concurrent users, secure defaults, budgets."""

from __future__ import annotations

import concurrent.futures
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.errors import BudgetExceededError, DemonstrationError, InfeasibleError
from app.splines import Demonstration, OptimizationConfig, optimize_demonstration
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "recordings" / "obstacle_course_synthetic.csv"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _start(folder: Path, env_extra: dict | None = None) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    env = os.environ | (env_extra or {})
    process = subprocess.Popen(
        [sys.executable, str(ROOT / "server.py"), "--no-gui", "--port", str(port), "--recordings", str(folder)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=env,
    )
    base = f"http://127.0.0.1:{port}"
    for _ in range(200):
        try:
            urllib.request.urlopen(f"{base}/api/health", timeout=1)
            return process, base
        except OSError:
            time.sleep(0.1)
    process.kill()
    raise RuntimeError("server did not start")


def _multipart(fields: dict[str, tuple[str, bytes]]) -> tuple[bytes, str]:
    boundary = "----studio-test-boundary"
    parts = []
    for name, (filename, data) in fields.items():
        disposition = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        parts.append(f"--{boundary}\r\nContent-Disposition: {disposition}\r\n\r\n".encode() + data + b"\r\n")
    return b"".join(parts) + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


def _post_recording(base: str, name: str, data: bytes, timeout: float = 30) -> dict:
    body, content_type = _multipart({"file": ("demo.csv", data), "name": ("", name.encode())})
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
    process, base = _start(folder, {"STUDIO_TEST_WRITE_PAUSE_S": "3"})
    try:
        kept = [_post_recording(base, f"kept-{k}", data) for k in range(2)]
        snapshot = {p.name: p.read_bytes() for p in folder.iterdir()}
        pool = concurrent.futures.ThreadPoolExecutor(1)
        pool.submit(_post_recording, base, "interrupted", data)
        deadline = time.time() + 20
        while time.time() < deadline and not list(folder.glob(".*.part")):
            time.sleep(0.05)
        assert list(folder.glob(".*.part")), "the save never started"
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
        pool.shutdown(wait=False, cancel_futures=True)
    finally:
        if process.poll() is None:
            process.kill()
    for name, content in snapshot.items():
        assert (folder / name).read_bytes() == content, f"{name} changed"
    process, base = _start(folder)
    try:
        listed = _list(base)
    finally:
        process.terminate()
        process.wait(timeout=10)
    assert sorted(e["id"] for e in listed) == sorted(e["id"] for e in kept)
    assert not list(folder.glob(".*.part")), "the restart cleans the leftovers of the interrupted save"
    for entry in listed:
        assert entry["n_samples"] == 6001


def test_concurrent_clients_optimize_and_download_without_errors(tmp_path):
    """8 concurrent clients optimizing and downloading for 6 s: no error, files intact."""
    folder = tmp_path / "recordings"
    process, base = _start(folder)
    try:
        entry = _post_recording(base, "shared", SAMPLE.read_bytes())
        before = (folder / f"{entry['id']}.csv").read_bytes()
        stop = time.time() + 6
        rng = np.random.default_rng(0)

        def client(seed: int) -> list[int]:
            local = np.random.default_rng(seed)
            statuses = []
            while time.time() < stop:
                payload = json.dumps(
                    {
                        "rho_min": float(local.uniform(0.004, 0.008)),
                        "constraint": ["box", "ball", "cylinder"][local.integers(3)],
                    }
                ).encode()
                request = urllib.request.Request(
                    f"{base}/api/recordings/{entry['id']}/optimize", payload, {"Content-Type": "application/json"}
                )
                with urllib.request.urlopen(request, timeout=60) as response:
                    statuses.append(response.status)
                with urllib.request.urlopen(
                    f"{base}/api/recordings/{entry['id']}/trajectory.csv?rate=20", timeout=60
                ) as r:
                    text = r.read().decode()
                    statuses.append(r.status)
                    assert text.startswith("t,x,y,z") and text.count("\n") == 1202  # header + 60 s at 20 Hz
            return statuses

        with concurrent.futures.ThreadPoolExecutor(8) as pool:
            results = list(pool.map(client, rng.integers(0, 1000, 8)))
        statuses = [s for r in results for s in r]
        assert statuses and all(s == 200 for s in statuses)
        assert (folder / f"{entry['id']}.csv").read_bytes() == before
    finally:
        process.terminate()
        process.wait(timeout=10)


def test_binding_elsewhere_warns_and_defaults_are_loopback():
    """The servers bind to 127.0.0.1 by default; another address prints a warning."""
    from app.server import parse_args

    assert parse_args([]).host == "127.0.0.1"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "server.py"), "--host", "0.0.0.0", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "warning: binding to 0.0.0.0" in proc.stderr
    assert proc.returncode != 0 and "port number" in proc.stderr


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


def test_time_budget_stops_a_hopeless_optimization_with_an_explanation():
    """rho_min far below the sensor noise: the budget runs out and says so, quickly."""
    rng = np.random.default_rng(0)
    t = np.linspace(0, 60, 6000)
    position = np.c_[0.4 + 0.1 * np.sin(t / 5), 0.1 * np.cos(t / 7), 0.3 + 0 * t] + 1e-3 * rng.normal(size=(6000, 3))
    demo = Demonstration(t, position, stiffness=np.ones(6000))
    start = time.perf_counter()
    with pytest.raises((BudgetExceededError, InfeasibleError), match="time budget|no spline"):
        optimize_demonstration(demo, OptimizationConfig(rho_min=1e-7, rho_max=1e-6, time_budget_s=1.0))
    assert time.perf_counter() - start < 5.0


def test_a_demonstration_that_stands_still_is_explained_or_solved():
    """Standing still: cylinder constraints explain why they cannot apply; ball constraints just work."""
    t = np.linspace(0, 5, 500)
    demo = Demonstration(t, np.tile([0.4, 0.0, 0.3], (500, 1)), stiffness=np.zeros(500))
    with pytest.raises(DemonstrationError, match="never moves"):
        optimize_demonstration(demo)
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
        ({"rho_min": 1e300, "rho_max": 1e301}, None),
        ({"lam": 1e12}, None),
        ({"lam": float("inf")}, "lambda must be a finite number"),
        ({"rho_max": float("nan")}, "rho_max must be a finite number"),
    ],
)
def test_absurd_rho_and_lambda(kwargs, message):
    """Absurd but finite values give a valid answer; non-finite ones are refused with a message."""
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
    process, base = _start(tmp_path / "recordings")
    try:
        for data in (b"", b"\x00\x01", b"t,x\n1,2\n", b"a;b;c\n" * 1000):
            with pytest.raises(urllib.error.HTTPError) as error:
                _post_recording(base, "bad", data)
            assert error.value.code == 422
        assert _post_recording(base, "good", SAMPLE.read_bytes())["n_samples"] == 6001
    finally:
        process.terminate()
        process.wait(timeout=10)
