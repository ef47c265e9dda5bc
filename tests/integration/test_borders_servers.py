"""The studio's borders that need real servers: the event loop stays free during a huge upload (server.py
in a subprocess), and the viser scene's own HTTP answers say who may frame it (a viser server on a port).

The rest of these borders are tested in process: tests/unit/test_borders.py and test_borders_round3.py.
"""

from __future__ import annotations

import json
import threading
import urllib.error
import urllib.request

import pytest
from support import StudioProcess, free_port, multipart, wait_for

from app.security import OriginPolicy


def test_health_answers_while_a_two_million_row_upload_is_parsed(tmp_path):
    """The event loop stays free: /api/health answers while the upload request is still being handled."""
    server = StudioProcess(tmp_path / "user", args=("--no-samples",))
    try:
        rows = "".join(f"{k * 1e-3:.3f},0.4,0.0,0.3,0.5\n" for k in range(2_000_000))
        body, content_type = multipart({"file": ("big.csv", ("t,x,y,z,stiffness\n" + rows).encode())})
        done = threading.Event()
        result = {}

        def upload():
            request = urllib.request.Request(f"{server.base}/api/recordings", body, {"Content-Type": content_type})
            with urllib.request.urlopen(request, timeout=300) as response:
                result["entry"] = json.loads(response.read())
            done.set()

        threading.Thread(target=upload, daemon=True).start()
        answered_during = 0
        while not done.is_set():
            with urllib.request.urlopen(f"{server.base}/api/health", timeout=30) as response:
                if not done.is_set() and response.status == 200:
                    answered_during += 1
        assert wait_for(lambda: "entry" in result, timeout=300)
        assert result["entry"]["n_samples"] == 2_000_000
        assert answered_during >= 3, "health did not answer while the upload was parsed"
    finally:
        server.stop()


def test_the_scene_may_be_framed_only_by_the_studios_page():
    """The viser scene's HTTP answers name the page's origins in frame-ancestors (no X-Frame-Options:
    it cannot name another origin), refusals included."""
    from app.viser_guard import guarded_viser_server

    page_port, scene_port = free_port(), free_port()
    policy = OriginPolicy.for_server("127.0.0.1", (page_port, scene_port))
    server = guarded_viser_server(policy, host="127.0.0.1", port=scene_port, verbose=False)
    try:
        assert server.get_port() == scene_port
        expected = f"frame-ancestors http://127.0.0.1:{page_port} http://localhost:{page_port}"
        with urllib.request.urlopen(f"http://127.0.0.1:{scene_port}/", timeout=30) as answer:
            assert answer.status == 200 and b"<html" in answer.read(4096).lower()
            assert answer.headers.get_all("Content-Security-Policy") == [expected]
            assert answer.headers.get("X-Frame-Options") is None
        foreign = urllib.request.Request(f"http://127.0.0.1:{scene_port}/", headers={"Origin": "http://evil.example"})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(foreign, timeout=30)
        assert refused.value.code == 403
        assert refused.value.headers.get_all("Content-Security-Policy") == [expected]
    finally:
        server.stop()
