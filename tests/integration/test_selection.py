"""The shared selection (GET/PUT /api/selection) and the server-sent events the page listens to."""

from __future__ import annotations

import json
import sys
import threading
import urllib.request

import pytest
from fastapi.testclient import TestClient
from support import RECORDINGS, StudioProcess, multipart, wait_for

from app.api import create_app
from app.studio import Studio

SAMPLE = RECORDINGS / "obstacle_course_synthetic.csv"


@pytest.fixture
def client(tmp_path):
    return TestClient(create_app(Studio.open(tmp_path / "user")))


def _upload(client) -> dict:
    return client.post("/api/recordings", files={"file": ("d.csv", SAMPLE.read_bytes(), "text/csv")}).json()


def test_a_change_through_the_api_is_what_every_face_reads(client):
    """PUT changes the one selection: GET and the studio's own object agree, and the version moves on."""
    entry = _upload(client)
    before = client.get("/api/selection").json()
    after = client.put("/api/selection", json={"recording_id": entry["id"], "parameters": {"rho_max": 0.03}}).json()
    assert after["recording_id"] == entry["id"] and after["parameters"]["rho_max"] == 0.03
    assert after["version"] > before["version"] and after["source"] == "page"
    assert client.get("/api/selection").json() == after
    assert client.app.state.studio.selection.get().to_dict() == after


@pytest.mark.parametrize(
    ("body", "status", "message"),
    [
        ({"recording_id": "nope"}, 404, "nope"),
        ({"parameters": {"rho_min": -1}}, 422, "rho_min must be in"),
        ({"parameters": {"rho_min": 0.03, "rho_max": 0.02}}, 422, "must not be larger than rho_max"),
        ({"parameters": {"bogus": 1}}, 422, "unknown parameters"),
        ({"result_id": "nope"}, 404, "nope"),
    ],
)
def test_a_bad_selection_is_refused_and_changes_nothing(client, body, status, message):
    """What optimize would refuse, the selection refuses too, with the same message; nothing changes."""
    entry = _upload(client)
    client.put("/api/selection", json={"recording_id": entry["id"]})
    before = client.get("/api/selection").json()
    response = client.put("/api/selection", json=body)
    assert response.status_code == status and message in response.json()["detail"]
    assert client.get("/api/selection").json() == before


def test_the_page_hears_of_an_upload_through_server_sent_events(tmp_path):
    """A real server: an upload by another client arrives on /api/events as a `recording` event."""
    server = StudioProcess(tmp_path / "user", args=("--no-samples",))
    lines: list[str] = []
    try:
        stream = urllib.request.urlopen(f"{server.base}/api/events", timeout=60)

        def read() -> None:
            try:
                for line in stream:
                    lines.append(line.decode())
            except (OSError, ValueError, AttributeError):  # closed under it (http.client: fp is None)
                pass

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        assert wait_for(lambda: "event: selection\n" in lines, timeout=30), lines
        body, content_type = multipart({"file": ("d.csv", SAMPLE.read_bytes())})
        request = urllib.request.Request(f"{server.base}/api/recordings", body, {"Content-Type": content_type})
        with urllib.request.urlopen(request, timeout=60) as response:
            entry = json.loads(response.read())
        assert wait_for(lambda: "event: recording\n" in lines, timeout=30), lines
        data = lines[lines.index("event: recording\n") + 1]
        assert json.loads(data.removeprefix("data: ")) == {"recording_id": entry["id"]}
        stream.close()
        reader.join(timeout=10)
    finally:
        server.stop()


def test_listeners_hear_of_concurrent_changes_in_version_order():
    """The page's threads and the panel's loop change the selection at once: every listener hears each
    version once and in order (the page keeps the newest version it has heard of)."""
    from app.selection import SharedSelection

    selection = SharedSelection()
    heard: list[int] = []
    selection.listeners.append(lambda s: heard.append(s.version))
    start = threading.Barrier(8)

    def change(k: int) -> None:
        start.wait()
        for n in range(200):
            selection.update(f"thread {k}", result_id=f"{k}-{n}")

    threads = [threading.Thread(target=change, args=(k,)) for k in range(8)]
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # the threads take turns as often as they can
    try:
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(switch)
    assert heard == list(range(1, 8 * 200 + 1))
