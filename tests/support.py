"""Helpers shared by the tests that start real servers: free ports, waits, a studio process."""

from __future__ import annotations

import http.server
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORDINGS = ROOT / "recordings"

__all__ = [
    "CHROMIUM",
    "CHROMIUM_FLAGS",
    "RECORDINGS",
    "ROOT",
    "ShiftedClock",
    "StudioProcess",
    "demonstration_file",
    "free_port",
    "get_json",
    "multipart",
    "push_once_started",
    "require_chromium",
    "serve_page",
    "run_app",
    "run_cli",
    "until_found",
    "wait_for",
]

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")  # Debian's; .ci/run installs it
CHROMIUM_FLAGS = [  # headless as root on these machines, nothing reaching out to the network
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def serve_page(html: str) -> tuple[http.server.HTTPServer, str]:
    """Serve one HTML page on a free port of 127.0.0.1 (another site to the studio), in a thread.

    Returns:
        The server (``shutdown()`` and ``server_close()`` it) and the page's URL.
    """

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (the http.server API)
            data = html.encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", free_port()), Page)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    return httpd, f"http://127.0.0.1:{httpd.server_address[1]}/"


def wait_for(condition, timeout: float = 30.0, interval: float = 0.05) -> bool:
    """Poll condition() until it is true (returns True) or the timeout passes (returns False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(interval)
    return bool(condition())


def until_found(look, timeout: float = 15.0) -> list:
    """What ``look()`` (an LSL discovery) finds, asked again until it finds something or ``timeout`` s pass.

    One discovery listens for a fixed time; a loaded machine may answer after it.
    """
    found: list = []
    wait_for(lambda: found.extend(look()) or bool(found), timeout)
    return found


def push_once_started(out, signal, t, started, chunk: int = 500, timeout: float = 20.0) -> None:
    """Push a recording into an LSL outlet for a guided capture that begins at the first sample.

    A capture starts at the newest sample it sees when it begins. Pushing faster than real time
    would let it begin anywhere in the recording. So the first sample goes alone, and the rest follows
    once ``started()`` is true (the capture shows its first prompt).
    """
    out.push_chunk(signal[:1], list(t[:1]))
    assert wait_for(started, timeout), "the capture never showed its first prompt"
    for k in range(1, len(signal), chunk):
        out.push_chunk(signal[k : k + chunk], list(t[k : k + chunk]))


class ShiftedClock:
    """A stand-in for the pylsl module whose ``local_clock`` runs ``ahead`` seconds ahead (an injected clock).

    ``inlet._pylsl = ShiftedClock(inlet._pylsl)``; then ``clock.ahead = 1.3`` makes 1.3 s pass at once for
    the inlet (its staleness and its arrival stamps alike), with no sleep.
    """

    def __init__(self, module) -> None:
        self._module = module
        self.ahead = 0.0

    def local_clock(self) -> float:
        return self._module.local_clock() + self.ahead

    def __getattr__(self, name: str):
        return getattr(self._module, name)


def multipart(fields: dict[str, tuple[str, bytes]]) -> tuple[bytes, str]:
    """A multipart/form-data body and its content type; fields map name -> (filename or "", data)."""
    boundary = "----studio-test-boundary"
    parts = []
    for name, (filename, data) in fields.items():
        disposition = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        parts.append(f"--{boundary}\r\nContent-Disposition: {disposition}\r\n\r\n".encode() + data + b"\r\n")
    return b"".join(parts) + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


class StudioProcess:
    """``server.py`` in a subprocess on free ports, started and waited for.

    Args:
        recordings: the user's recordings folder.
        gui: start the 3D scene too.
        args: more command-line arguments.
        env: more environment variables.
        script: run this Python file instead of server.py (it must call app.cli.serve.main).

    Attributes:
        output: the server's output lines so far (read continuously, so a chatty server never
            blocks on a full pipe; tests show the tail when they fail).
    """

    def __init__(
        self,
        recordings: Path,
        gui: bool = False,
        args: tuple[str, ...] = (),
        env: dict | None = None,
        script: Path | None = None,
    ) -> None:
        self.port = free_port()
        self.viser_port = free_port() if gui else None
        command = [sys.executable, str(script or ROOT / "server.py"), "--port", str(self.port)]
        command += ["--recordings", str(recordings)]
        command += ["--viser-port", str(self.viser_port)] if gui else ["--no-gui"]
        self.process = subprocess.Popen(
            [*command, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            env=os.environ | {"PYTHONPATH": str(ROOT)} | (env or {}),
            cwd=ROOT,
        )
        self.base = f"http://127.0.0.1:{self.port}"
        self.output: list[str] = []
        threading.Thread(target=self._drain, daemon=True).start()
        if not wait_for(self._healthy, timeout=60, interval=0.1):
            self.stop()
            raise RuntimeError(f"the studio did not start:\n{''.join(self.output[-40:])}")

    def _drain(self) -> None:
        for line in self.process.stdout:
            self.output.append(line.decode(errors="replace"))

    def _healthy(self) -> bool:
        if self.process.poll() is not None:
            return False
        try:
            with urllib.request.urlopen(f"{self.base}/api/health", timeout=1):
                return True
        except OSError:
            return False

    def stop(self) -> None:
        """Terminate the process (kill it after 10 s)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def run_app(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m app ARGS`` run to its end in a process of its own, its stdout and stderr captured as text."""
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True, cwd=cwd)


def run_cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m app ARGS`` in this process (``app.cli.main``, as ``python -m app`` calls it): the same exit
    status, stdout and stderr as :func:`run_app`, without starting an interpreter and importing the app."""
    import contextlib
    import io
    import os

    from app.cli import main

    out, err = io.StringIO(), io.StringIO()
    before = os.getcwd()
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exit_:  # argparse's refusals and --help
                code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    finally:
        os.chdir(before)
    return subprocess.CompletedProcess(["python", "-m", "app", *args], code, out.getvalue(), err.getvalue())


def demonstration_file(folder: Path, demonstration, name: str = "demo.csv") -> Path:
    """The path of a demonstration CSV (docs/formats.md) written into folder."""
    from app.io import demonstration_csv

    path = folder / name
    path.write_text(demonstration_csv(demonstration))
    return path


def get_json(url: str, timeout: float = 10.0):
    """The JSON body of a GET (urllib raises HTTPError on a 4xx or 5xx)."""
    import json

    with urllib.request.urlopen(url, timeout=timeout) as response:
        return json.loads(response.read())


def require_chromium() -> None:
    """Fail (never skip: CI runs the browser suites) when Chromium is not installed."""
    import pytest

    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium (.ci/run does this)")


PAGE_PORT, SCENE_PORT = 8000, 8080  # the ports an in-process app is told it serves (no socket is opened)
OWN = f"http://127.0.0.1:{PAGE_PORT}"


def plain_demo(n: int = 200, span_s: float = 20.0) -> str:
    """A small, reachable t,x,y,z,stiffness demonstration CSV (a slow wave in front of the Panda)."""
    import numpy as np

    t = np.linspace(0, span_s, n)
    rows = "".join(f"{a:.6f},{0.4 + 0.1 * np.sin(a / 3):.6f},{0.05 * np.cos(a / 4):.6f},0.3,0.5\n" for a in t)
    return "t,x,y,z,stiffness\n" + rows


def own_client(studio):
    """A TestClient of the studio's app answering as the studio's own page (OWN), with its origin policy."""
    from fastapi.testclient import TestClient

    from app.api import create_app
    from app.security import OriginPolicy

    policy = OriginPolicy.for_server("127.0.0.1", (PAGE_PORT, SCENE_PORT))
    return TestClient(create_app(studio, policy=policy), base_url=OWN)
