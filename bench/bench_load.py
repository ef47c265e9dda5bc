"""Load on the HTTP API: round trips under concurrent clients, and /api/health while the studio works.

Starts ``server.py --no-gui`` on loopback (nothing leaves the machine) and prints, in the same
process and run:
1. optimize + CSV download round trips with 1 and with N concurrent clients (p50 / p95 of the
   successful ones, the optimize and the CSV apart, next to the figures before issue 25: optimize
   1.7 s + CSV 1.4 s for one client, goal <= 300 ms; N clients: goal 0 failures and >= 5 round
   trips/s). A 503 "busy" answer is counted apart, never as a failure or in the latencies: the
   client waits its Retry-After and asks again (its result stays downloadable for 10 minutes);
2. the latency of /api/health alone (the baseline), while a 2,000,000-row upload is parsed, and while
   45 optimizations are queued at once (goal: <= 100 ms), as ratios to the baseline.
Every request loop is bounded in count and time.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from support import StudioProcess, multipart  # noqa: E402


def _upload(base: str, data: bytes, timeout: float = 30) -> str:
    body, content_type = multipart({"file": ("demo.csv", data)})
    request = urllib.request.Request(f"{base}/api/recordings", body, {"Content-Type": content_type})
    with urllib.request.urlopen(request, timeout=timeout) as response:
        return json.loads(response.read())["id"]


def _optimize(base: str, recording: str, payload: dict, timeout: float = 120) -> tuple[str, str | None, float]:
    """('ok', result_id, 0) | ('busy', None, retry_after_s) | ('failed', None, 0)."""
    request = urllib.request.Request(
        f"{base}/api/recordings/{recording}/optimize",
        json.dumps(payload).encode(),
        {"Content-Type": "application/json"},
    )
    try:
        with urllib.request.urlopen(request, timeout=timeout) as response:
            return "ok", json.loads(response.read())["result_id"], 0.0
    except urllib.error.HTTPError as error:
        if error.code == 503:
            return "busy", None, float(error.headers.get("Retry-After") or 1)
        return "failed", None, 0.0
    except OSError:
        return "failed", None, 0.0


def _download(url: str, stop: float, timeout: float = 120) -> tuple[str, int]:
    """('ok', busy answers waited for) | ('failed', ...): a 503 is waited for (Retry-After) and asked again."""
    busy = 0
    while True:
        try:
            urllib.request.urlopen(url, timeout=timeout).read()
            return "ok", busy
        except urllib.error.HTTPError as error:
            if error.code != 503 or time.time() > stop + 60:
                return "failed", busy
            busy += 1
            time.sleep(min(float(error.headers.get("Retry-After") or 1), 2.0))
        except OSError:
            return "failed", busy


def _round_trips(base: str, recording: str, clients: int, seconds: float) -> dict:
    stop = time.time() + seconds

    def client(seed: int) -> dict:
        rng = np.random.default_rng(seed)
        out = {"optimize": [], "csv": [], "busy": 0, "failed": 0}
        for _ in range(10_000):
            if time.time() >= stop:
                break
            payload = {"rho_min": float(rng.uniform(0.004, 0.008)), "constraint": str(rng.choice(["box", "ball"]))}
            start = time.perf_counter()
            outcome, result_id, retry = _optimize(base, recording, payload)
            if outcome != "ok":
                out[outcome] += 1
                time.sleep(min(retry, 0.5) if outcome == "busy" else 0.0)
                continue
            solved = time.perf_counter()
            url = f"{base}/api/recordings/{recording}/trajectory.csv?rate=20&result={result_id}"
            outcome, busy = _download(url, stop)
            out["busy"] += busy
            if outcome != "ok":
                out["failed"] += 1
                continue
            out["optimize"].append(solved - start)
            out["csv"].append(time.perf_counter() - solved)
        return out

    with concurrent.futures.ThreadPoolExecutor(clients) as pool:
        results = list(pool.map(client, range(clients)))
    return {
        "optimize": [x for r in results for x in r["optimize"]],
        "csv": [x for r in results for x in r["csv"]],
        "busy": sum(r["busy"] for r in results),
        "failed": sum(r["failed"] for r in results),
    }


def _health_latencies(base: str, while_running: threading.Event | None, count: int = 200) -> np.ndarray:
    latencies = []
    for _ in range(count):
        if while_running is not None and while_running.is_set():
            break
        start = time.perf_counter()
        urllib.request.urlopen(f"{base}/api/health", timeout=60).read()
        latencies.append(time.perf_counter() - start)
        time.sleep(0.01)
    return np.array(latencies) * 1e3


def _print_health(label: str, lat: np.ndarray, baseline: float) -> None:
    if lat.size == 0:
        print(f"  health {label}: no sample (the load finished first)")
        return
    p50, p95, peak = np.percentile(lat, 50), np.percentile(lat, 95), lat.max()
    print(
        f"  health {label}: {lat.size} requests, p50 {p50:.1f} ms, p95 {p95:.1f} ms, max {peak:.1f} ms "
        f"({p95 / baseline:.1f}x the idle p95; goal <= 100 ms)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--round-trips-only", action="store_true", help="skip the /api/health part")
    parser.add_argument(
        "--demo",
        default=str(ROOT / "recordings" / "obstacle_course_synthetic.csv"),
        help="the demonstration optimized and downloaded (default: the bundled obstacle course)",
    )
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="studio-load-"))
    server = StudioProcess(folder, args=("--no-samples",))
    base = server.base
    try:
        demo = Path(args.demo)
        recording = _upload(base, demo.read_bytes())
        rows = demo.read_text().count("\n") - 1
        print(f"optimize + CSV (rate=20) of {demo.name} ({rows} samples) on {base}")
        for clients, seconds in ((1, min(10.0, args.seconds)), (args.clients, args.seconds)):
            result = _round_trips(base, recording, clients, seconds)
            optimize, csv = (np.array(result[k]) * 1e3 for k in ("optimize", "csv"))
            total = optimize + csv
            if total.size:
                figures = (
                    f"round trip p50 {np.percentile(total, 50):.0f} ms (optimize {np.percentile(optimize, 50):.0f} "
                    f"+ CSV {np.percentile(csv, 50):.0f}), p95 {np.percentile(total, 95):.0f} ms"
                )
            else:
                figures = "no round trip"
            goal = (
                "before issue 25: optimize 1.7 s + CSV 1.4 s; goal <= 300 ms"
                if clients == 1
                else "goal: 0 failures, >= 5 round trips/s"
            )
            print(
                f"  {clients:>3} client(s), {seconds:.0f} s: {total.size} round trips, {figures}, "
                f"{total.size / seconds:.1f}/s; {result['busy']} answered busy (503, waited and asked again), "
                f"{result['failed']} failed   [{goal}]"
            )

        if args.round_trips_only:
            return
        idle = _health_latencies(base, None, 100)
        baseline = float(np.percentile(idle, 95))
        _print_health("idle (baseline)", idle, baseline)

        rows = "".join(f"{k * 1e-3:.3f},0.4,0.0,0.3,0.5\n" for k in range(2_000_000))
        big = ("t,x,y,z,stiffness\n" + rows).encode()
        done = threading.Event()

        def upload() -> None:
            _upload(base, big, timeout=600)
            done.set()

        worker = threading.Thread(target=upload)
        start = time.perf_counter()
        worker.start()
        time.sleep(0.2)
        _print_health("during a 2,000,000-row upload", _health_latencies(base, done, 2000), baseline)
        worker.join()
        print(f"    (the upload took {time.perf_counter() - start:.1f} s)")

        finished = threading.Event()
        outcomes: list[str] = []

        def burst() -> None:
            with concurrent.futures.ThreadPoolExecutor(45) as pool:
                payloads = [{"rho_min": 0.004 + 1e-5 * k, "constraint": "cylinder"} for k in range(45)]
                outcomes.extend(o for o, _, _ in pool.map(lambda p: _optimize(base, recording, p), payloads))
            finished.set()

        threading.Thread(target=burst).start()
        time.sleep(0.2)
        _print_health("with 45 optimizations sent at once", _health_latencies(base, finished, 2000), baseline)
        finished.wait(600)
        print(
            f"    (of the 45: {outcomes.count('ok')} ran, {outcomes.count('busy')} refused busy with Retry-After, "
            f"{outcomes.count('failed')} failed)"
        )
    finally:
        server.stop()


if __name__ == "__main__":
    main()
