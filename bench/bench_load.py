"""Load benchmark of the studio's HTTP API (issue 7): concurrent users on loopback.

    python bench/bench_load.py [--clients 20] [--seconds 30]

Starts ``server.py --no-gui`` on a free loopback port, uploads the sample demonstration, then runs
N concurrent clients that each optimize (random rho and constraint) and download the trajectory,
in a bounded loop that stops by itself. Prints p50 / p95 latency and throughput, with a single
client run first in the same process as the baseline. Only 127.0.0.1 is ever contacted.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _upload(base: str) -> str:
    boundary = "----bench"
    data = (ROOT / "recordings" / "obstacle_course_synthetic.csv").read_bytes()
    body = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="demo.csv"\r\n\r\n'.encode()
        + data
        + f"\r\n--{boundary}--\r\n".encode()
    )
    request = urllib.request.Request(
        f"{base}/api/recordings", body, {"Content-Type": f"multipart/form-data; boundary={boundary}"}
    )
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.loads(response.read())["id"]


def _run(base: str, recording: str, clients: int, seconds: float) -> tuple[list[float], int]:
    stop = time.time() + seconds

    def client(seed: int) -> tuple[list[float], int]:
        rng = np.random.default_rng(seed)
        latencies, errors = [], 0
        while time.time() < stop:
            payload = json.dumps(
                {
                    "rho_min": float(rng.uniform(0.004, 0.008)),
                    "constraint": str(rng.choice(["box", "ball", "cylinder"])),
                }
            ).encode()
            start = time.perf_counter()
            try:
                request = urllib.request.Request(
                    f"{base}/api/recordings/{recording}/optimize", payload, {"Content-Type": "application/json"}
                )
                urllib.request.urlopen(request, timeout=120).read()
                urllib.request.urlopen(f"{base}/api/recordings/{recording}/trajectory.csv?rate=20", timeout=120).read()
            except OSError:
                errors += 1
            latencies.append(time.perf_counter() - start)
        return latencies, errors

    with concurrent.futures.ThreadPoolExecutor(clients) as pool:
        results = list(pool.map(client, range(clients)))
    return [x for r in results for x in r[0]], sum(r[1] for r in results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args()
    port = _free_port()
    folder = tempfile.mkdtemp(prefix="studio-load-")
    server = subprocess.Popen(
        [sys.executable, str(ROOT / "server.py"), "--no-gui", "--port", str(port), "--recordings", folder],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(200):
            try:
                urllib.request.urlopen(f"{base}/api/health", timeout=1)
                break
            except OSError:
                time.sleep(0.1)
        recording = _upload(base)
        print(f"optimize + download of a 60 s, 6,000-sample demonstration on {base}")
        for clients, seconds in ((1, min(10.0, args.seconds)), (args.clients, args.seconds)):
            latencies, errors = _run(base, recording, clients, seconds)
            lat = np.array(latencies) * 1e3
            print(
                f"  {clients:>3} client(s), {seconds:.0f} s: {len(lat)} round trips, {errors} errors, "
                f"p50 {np.percentile(lat, 50):.0f} ms, p95 {np.percentile(lat, 95):.0f} ms, "
                f"{len(lat) / seconds:.1f} round trips/s"
            )
    finally:
        server.terminate()
        server.wait(timeout=10)


if __name__ == "__main__":
    main()
